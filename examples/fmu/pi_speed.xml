<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="pi_speed"
    guid="{5b0c3f2e-6d1a-4c77-9b1e-0e7f2a6d51c4}"
    description="PI speed controller with clamping anti-windup (N m from rad/s)"
    generationTool="ev_rig examples/fmu" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="pi_speed" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="omega_ref_rad_per_s" valueReference="0" causality="input"
        variability="continuous" description="wheel speed reference (rad/s)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_rad_per_s" valueReference="1" causality="input"
        variability="continuous" description="measured speed, the side's mean (rad/s)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="torque_ref_n_m" valueReference="2" causality="output"
        variability="discrete" initial="exact" description="torque reference (N m)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="kp" valueReference="3" causality="parameter" variability="fixed"
        initial="exact" description="proportional gain (N m s/rad)">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="ki" valueReference="4" causality="parameter" variability="fixed"
        initial="exact" description="integral gain (N m/rad)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="torque_limit_n_m" valueReference="5" causality="parameter"
        variability="fixed" initial="exact" description="upper output limit (N m)">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="lower_limit_n_m" valueReference="6" causality="parameter"
        variability="fixed" initial="exact" description="lower output limit (N m)">
      <Real start="-1"/>
    </ScalarVariable>
    <ScalarVariable name="fail_at_s" valueReference="7" causality="parameter"
        variability="fixed" initial="exact"
        description="doStep fails from this time on (s); negative: never">
      <Real start="-1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
