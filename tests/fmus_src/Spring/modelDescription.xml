<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Spring" guid="{1f6e9a3c-7b24-4d85-a0c9-6e3b8d2f5a17}"
  description="vsj-cosim test FMU: spring k and damper d between two masses, f1 = k (x2 - x1) + d (v2 - v1), f2 = -f1 (direct feed-through; issue 20's two-mass oscillator)"
  generationTool="tests/fmus_src" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="spring" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="x1" valueReference="0" causality="input" variability="continuous"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="v1" valueReference="1" causality="input" variability="continuous"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="x2" valueReference="2" causality="input" variability="continuous"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="v2" valueReference="3" causality="input" variability="continuous"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="f1" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real unit="N"/></ScalarVariable>
    <ScalarVariable name="f2" valueReference="5" causality="output" variability="continuous" initial="calculated"><Real unit="N"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="6" causality="parameter" variability="fixed"><Real start="1" unit="N/m"/></ScalarVariable>
    <ScalarVariable name="d" valueReference="7" causality="parameter" variability="fixed"><Real start="0" unit="N.s/m"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="1 2 3 4" dependenciesKind="fixed fixed fixed fixed"/>
      <Unknown index="6" dependencies="1 2 3 4" dependenciesKind="fixed fixed fixed fixed"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="1 2 3 4 7 8"/>
      <Unknown index="6" dependencies="1 2 3 4 7 8"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
