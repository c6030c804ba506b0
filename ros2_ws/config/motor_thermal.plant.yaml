# Overlay of plant.yaml (a further --params-file): each motor's stator and rotor resistance
# follows its winding's and its cage's temperature every control tick (plant.yaml's
# motor_thermal section gives the network and the coefficients; ev_plant.motor_thermal). The
# controllers keep their nominal machine, so a warm motor shows the estimator mismatch it
# shows on a real drive.
plant:
  ros__parameters:
    motor_thermal:
      resistance_feedback: true
