<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="BallME" guid="{0d6a1f2e-5b7c-4e38-9f1a-2c4b8e6d7a90}"
  description="vsj-cosim test FMU: FMI 2.0 Model Exchange bouncing ball (a state event per impact)"
  generationTool="tests/fmus_src" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="ballme"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="h" valueReference="1" description="height above the floor" causality="output" variability="continuous" initial="exact"><Real unit="m" start="1"/></ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="3" description="vertical velocity, up positive" causality="output" variability="continuous" initial="exact"><Real unit="m/s" start="0"/></ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated"><Real unit="m/s2" derivative="3"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="5" description="gravity" causality="parameter" variability="fixed"><Real unit="m/s2" start="9.81" min="0"/></ScalarVariable>
    <ScalarVariable name="e" valueReference="6" description="coefficient of restitution" causality="parameter" variability="tunable"><Real start="0.7" min="0" max="1"/></ScalarVariable>
    <ScalarVariable name="v_min" valueReference="7" description="slowest rebound; slower ones leave the ball at rest" causality="parameter" variability="fixed"><Real unit="m/s" start="1e-3" min="0"/></ScalarVariable>
    <ScalarVariable name="bounces" valueReference="8" description="impacts so far" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="max_bounces" valueReference="9" description="the impact that reaches it ends the run" causality="parameter" variability="fixed"><Integer start="1000000" min="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/><Unknown index="3"/><Unknown index="8"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2"/><Unknown index="4"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2"/><Unknown index="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
