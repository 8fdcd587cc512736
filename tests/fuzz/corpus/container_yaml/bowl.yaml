# Default receiver: 90 mm inner diameter, 80 mm deep (~509 ml), on the instrumented tray.
name: bowl
inner_diameter: 0.09
depth: 0.08
wall_thickness: 0.003
bottom_thickness: 0.004
mass_kg: 0.2
