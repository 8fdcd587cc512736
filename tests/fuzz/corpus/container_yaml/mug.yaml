# A plain mug: 80 mm inner diameter, 95 mm deep, no spout, a small flared lip.
name: mug
inner_diameter: 0.08
depth: 0.095
wall_thickness: 0.004
bottom_thickness: 0.005
lip_width: 0.003
lip_height: 0.008
mass_kg: 0.3
