<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="six_step"
    guid="{9d4e7a61-2f3b-4c85-a0d6-7c1b5e8f3a92}"
    description="Six-step switching law at a fixed frequency and duty (switch states)"
    generationTool="ev_rig examples/fmu" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="six_step" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="t_s" valueReference="0" causality="input"
        variability="continuous" description="the switching period's start (s)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="torque_ref_n_m" valueReference="1" causality="input"
        variability="continuous" description="torque reference; its sign sets the direction (N m)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="s_a" valueReference="2" causality="output"
        variability="discrete" initial="exact" description="switch state of leg a (0 or 1)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="s_b" valueReference="3" causality="output"
        variability="discrete" initial="exact" description="switch state of leg b (0 or 1)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="s_c" valueReference="4" causality="output"
        variability="discrete" initial="exact" description="switch state of leg c (0 or 1)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="frequency_hz" valueReference="5" causality="parameter"
        variability="fixed" initial="exact" description="the sequence frequency f (Hz)">
      <Real start="5"/>
    </ScalarVariable>
    <ScalarVariable name="duty" valueReference="6" causality="parameter"
        variability="fixed" initial="exact" description="the active share d of each sixth (0 to 1)">
      <Real start="0.1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
