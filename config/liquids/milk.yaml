# Milk. Density: Table 3.3 (0.99 g/ml); viscosity: common value (~2 cP; not in Table 3.4).
# FleX values: Table 3.5.
name: milk
density: 990
viscosity_cp: 2.0
xsph_viscosity: 0.1
viscosity_passes: 1
vorticity: 0.01
cohesion: 0.03
adhesion: 0.0
surface_tension: 0.02
static_friction: 0.5
dynamic_friction: 0.5
wall_drag: 0.02
damping: 0.0
flex: {adhesion: 0, cohesion: 0.03, surface_tension: 0, viscosity: 0.5, static_friction: 0.5,
       dynamic_friction: 0.5, dissipation: 0, damping: 0, solid_rest: 0.01, fluid_rest: 0.15,
       particle_friction: 0.5, buoyancy: 2.1, table: "3.5"}
