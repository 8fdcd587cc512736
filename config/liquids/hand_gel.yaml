# Hand-gel (hygiene gel). Density: Table 3.3 (0.81 g/ml); viscosity: Table 3.4 (4.85 cP).
# FleX values: Table 3.5.
name: hand_gel
density: 810
viscosity_cp: 4.85
xsph_viscosity: 0.2
viscosity_passes: 1
vorticity: 0.0
cohesion: 0.04
adhesion: 0.0
surface_tension: 0.02
static_friction: 0.1
dynamic_friction: 0.1
wall_drag: 0.02
damping: 0.0
flex: {adhesion: 0, cohesion: 0.04, surface_tension: 0, viscosity: 0.5, static_friction: 0.1,
       dynamic_friction: 0.1, dissipation: 0.2, damping: 0, solid_rest: 0.001, fluid_rest: 0.15,
       particle_friction: 1, buoyancy: 2.2, table: "3.5"}
