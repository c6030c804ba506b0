# Overlay of plant.yaml: the rear-right tyre's rolling radius, 0.32 m * 0.98 (a worn tread loses
# ~6 mm of radius; under-inflation does the same).
plant:
  ros__parameters:
    wheels:
      rr:
        wheel_radius_m: 0.3136
