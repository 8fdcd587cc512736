# A bottle: 70 mm body, 30 mm neck (inner), 150 mm deep.
name: bottle
inner_diameter: 0.07
depth: 0.15
wall_thickness: 0.003
bottom_thickness: 0.004
neck_diameter: 0.03
neck_height: 0.03
mass_kg: 0.25
