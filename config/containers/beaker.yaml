# Unseen test source (issue 15 §6): a tall, narrow lab beaker, 62 mm inner diameter, 130 mm deep
# (~390 ml), with a pouring spout.
name: beaker
inner_diameter: 0.062
depth: 0.13
wall_thickness: 0.002
bottom_thickness: 0.003
spout_width_deg: 30
spout_depth: 0.005
mass_kg: 0.1
