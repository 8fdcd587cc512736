# Unseen test source (issue 15 §6): a tall, narrow lab beaker, 58 mm inner diameter, 125 mm deep
# (~330 ml), with a pouring spout.
name: beaker
inner_diameter: 0.058
depth: 0.125
wall_thickness: 0.002
bottom_thickness: 0.003
spout_width_deg: 30
spout_depth: 0.005
mass_kg: 0.1
