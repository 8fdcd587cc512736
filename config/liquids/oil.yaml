# Rapeseed oil. Density: Table 3.3 (0.92 g/ml); viscosity: Table 3.4 "Oil" (1.39 cP by the
# marble test; handbook values for rapeseed oil are ~60-70 cP). FleX values: Table 6.2.
name: oil
density: 920
viscosity_cp: 1.39
xsph_viscosity: 0.15
viscosity_passes: 1
vorticity: 0.0
cohesion: 0.03
adhesion: 0.02
surface_tension: 0.01
static_friction: 0.3
dynamic_friction: 0.3
wall_drag: 0.03
damping: 0.0
flex: {adhesion: 0.001, cohesion: 0.001, surface_tension: 0.0001, viscosity: 6.5, table: "6.2"}
