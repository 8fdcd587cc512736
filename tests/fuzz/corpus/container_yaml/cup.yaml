# Default source: a 3D-printed-style cup, 70 mm inner diameter, 90 mm deep (~346 ml),
# with a 40 deg spout notch on the pouring side (+x). Format: docs/pouring.md.
name: cup
inner_diameter: 0.07
depth: 0.09
wall_thickness: 0.003
bottom_thickness: 0.004
spout_width_deg: 40
spout_depth: 0.004
mass_kg: 0.12
