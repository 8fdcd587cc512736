# Ink. Density and viscosity: common values for water-based ink (~1.0 g/ml, ~3 cP).
# FleX values: Table 6.2.
name: ink
density: 1000
viscosity_cp: 3.0
xsph_viscosity: 0.05
viscosity_passes: 1
vorticity: 0.02
cohesion: 0.05
adhesion: 0.0
surface_tension: 0.03
static_friction: 0.1
dynamic_friction: 0.1
wall_drag: 0.0
damping: 0.0
flex: {adhesion: 0.0001, cohesion: 0.0025, surface_tension: 0.0075, viscosity: 0.05, table: "6.2"}
