# Dish soap (washing-up liquid). Density: Table 3.3 "Washing soap" (1.06 g/ml); viscosity:
# Table 3.4 (14.99 cP). FleX values: Table 3.5.
name: dish_soap
density: 1060
viscosity_cp: 14.99
xsph_viscosity: 0.5
viscosity_passes: 2
vorticity: 0.0
cohesion: 0.05
adhesion: 0.05
surface_tension: 0.02
static_friction: 0.5
dynamic_friction: 0.5
wall_drag: 0.1
damping: 0.5
flex: {adhesion: 0, cohesion: 0.05, surface_tension: 0, viscosity: 0.8, static_friction: 0.5,
       dynamic_friction: 0.5, dissipation: 5, damping: 0.5, solid_rest: 0.001, fluid_rest: 0.16,
       particle_friction: 0.5, buoyancy: 3, table: "3.5"}
