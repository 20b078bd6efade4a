<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="1.0"
  modelName="integrator1"
  modelIdentifier="integrator1"
  guid="{2f0d7a54-6b1e-4c3a-9e77-0b5d1c9a4e21}"
  description="Integrator x' = u, exact for an input held over the step (hand-written FMI 1.0 co-simulation test fixture)"
  generationTool="uvms-cosim tests/foreign (hand-written C)"
  variableNamingConvention="flat"
  numberOfContinuousStates="0"
  numberOfEventIndicators="0">
  <DefaultExperiment startTime="0" stopTime="1" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="x_start" valueReference="0" description="initial value of x" variability="parameter" causality="internal">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="1" description="input, the derivative of x" variability="continuous" causality="input">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="2" description="state and output" variability="continuous" causality="output">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities
        canHandleVariableCommunicationStepSize="true"
        canHandleEvents="false"
        canRejectSteps="false"
        canInterpolateInputs="false"
        maxOutputDerivativeOrder="0"
        canRunAsynchronuously="false"
        canBeInstantiatedOnlyOncePerProcess="false"
        canNotUseMemoryManagementFunctions="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
