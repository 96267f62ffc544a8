<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Lag1" modelIdentifier="lag1" guid="{8c2f3b70-4a1e-4d59-b1f6-3e0c7d9a2b41}"
  description="vsj-cosim test FMU: FMI 1.0 co-simulation first-order lag" generationTool="tests/fmus_src"
  numberOfContinuousStates="0" numberOfEventIndicators="0">
  <DefaultExperiment startTime="0" stopTime="1" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="tau" valueReference="2" causality="internal" variability="parameter"><Real start="0.1"/></ScalarVariable>
    <ScalarVariable name="above" valueReference="3" causality="output" variability="discrete"><Boolean/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="4" causality="output" variability="discrete"><Integer/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true" canHandleEvents="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
