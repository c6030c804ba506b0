# Overlay of plant.yaml (layered on top, as a second --params-file): only the rear-left motor's
# rotor resistance, 0.2205 ohm * 1.3.
plant:
  ros__parameters:
    wheels:
      rl:
        motor:
          r_r_ohm: 0.28665
