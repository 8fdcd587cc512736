# Water. Density: common value (Table 3.3 has no water row); viscosity: Table 3.4.
# FleX values: Table 3.5 (RRS simulator) and, where the liquid is there, Table 6.2 (PourNet).
# Solver fields are explained in docs/liquids.md.
name: water
density: 1000
viscosity_cp: 0.87
xsph_viscosity: 0.02
viscosity_passes: 1
vorticity: 0.02
cohesion: 0.03
adhesion: 0.0
surface_tension: 0.02
static_friction: 0.1
dynamic_friction: 0.1
wall_drag: 0.0
damping: 0.0
flex: {adhesion: 0.0001, cohesion: 0.001, surface_tension: 0.005, viscosity: 0.01,
       static_friction: 0.1, dynamic_friction: 0.1, dissipation: 0, damping: 0,
       solid_rest: 0.005, fluid_rest: 0.14, particle_friction: 1, buoyancy: 2, table: "3.5 + 6.2"}
