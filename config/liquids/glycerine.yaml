# Glycerine. Density and viscosity: common values (1.26 g/ml, ~1400 cP at 20 C).
# FleX values: Table 6.2.
name: glycerine
density: 1260
viscosity_cp: 1410
xsph_viscosity: 0.7
viscosity_passes: 3
vorticity: 0.0
cohesion: 0.05
adhesion: 0.1
surface_tension: 0.01
static_friction: 0.5
dynamic_friction: 0.5
wall_drag: 0.15
damping: 1.0
flex: {adhesion: 0.005, cohesion: 0.001, surface_tension: 0.0001, viscosity: 50, table: "6.2"}
