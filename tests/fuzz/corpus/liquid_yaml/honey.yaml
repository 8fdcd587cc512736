# Honey. Density: Table 3.3 (1.5 g/ml); viscosity: Table 3.4 (302 cP, the marble test).
# FleX values: Table 3.5 (friction, dissipation, damping) and Table 6.2 (adhesion .. viscosity).
name: honey
density: 1500
viscosity_cp: 302.35
xsph_viscosity: 0.9
viscosity_passes: 6
vorticity: 0.0
cohesion: 0.1
adhesion: 0.3
surface_tension: 0.02
static_friction: 1.0
dynamic_friction: 1.0
wall_drag: 0.3
damping: 2.0
flex: {adhesion: 0.025, cohesion: 0.001, surface_tension: 0.0001, viscosity: 65,
       static_friction: 1, dynamic_friction: 1, dissipation: 4, damping: 2, solid_rest: 0.05,
       fluid_rest: 0.16, particle_friction: 1, buoyancy: 3, table: "3.5 + 6.2"}
