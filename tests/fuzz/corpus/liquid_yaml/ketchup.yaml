# Ketchup. Density: common value (~1.15 g/ml); viscosity: common value (shear thinning, of
# the order of 5e4 cP at rest). FleX values: Table 3.5 and Table 6.2.
name: ketchup
density: 1150
viscosity_cp: 50000
xsph_viscosity: 1.0
viscosity_passes: 8
vorticity: 0.0
cohesion: 0.3
adhesion: 1.0
surface_tension: 0.02
static_friction: 2.0
dynamic_friction: 2.0
wall_drag: 0.5
damping: 2.0
flex: {adhesion: 0.1, cohesion: 0.001, surface_tension: 0.00001, viscosity: 80,
       static_friction: 2, dynamic_friction: 2, dissipation: 0.2, damping: 2, solid_rest: 1,
       fluid_rest: 0.16, particle_friction: 2, buoyancy: 1, table: "3.5 + 6.2"}
