<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Mass" guid="{8c2d4b1e-5a37-4f60-9e1b-2d7a3c5f8e41}"
  description="vsj-cosim test FMU: a mass m x'' = F, the force held over each step and integrated exactly (issue 20's two-mass oscillator)"
  generationTool="tests/fmus_src" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="mass" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="F" valueReference="0" causality="input" variability="continuous"><Real start="0" unit="N"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="m" valueReference="3" causality="parameter" variability="fixed"><Real start="1" unit="kg"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="4" causality="parameter" variability="fixed"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="v0" valueReference="5" causality="parameter" variability="fixed"><Real start="0" unit="m/s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="5"/>
      <Unknown index="3" dependencies="6"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
