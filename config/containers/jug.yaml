# Unseen test source (issue 15 §6): a wide, shallow measuring jug, 95 mm inner diameter, 75 mm
# deep (~530 ml), flared lip and a broad spout.
name: jug
inner_diameter: 0.095
depth: 0.075
wall_thickness: 0.003
bottom_thickness: 0.004
lip_width: 0.004
lip_height: 0.01
spout_width_deg: 50
spout_depth: 0.006
mass_kg: 0.28
