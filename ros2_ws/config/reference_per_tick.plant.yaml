# Overlay of plant.yaml (a further --params-file): the driver and the electronic differential
# run every control tick (tv_s = tc_s) instead of every 10 ms: a reference and its rate every
# tick, ten times the vehicle-rate messages. On a drive cycle, linear between its samples, the
# speed loops see the same references as with the 10 ms period and its ramp (to rounding);
# the overlay is there to check that, and to study a driver model that acts every tick.
plant:
  ros__parameters:
    sim:
      tv_s: 0.001
