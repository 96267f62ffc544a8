<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="LagME" guid="{4a8e2d17-6c3b-4f95-a0d2-7b1e9c5f3a68}"
  description="vsj-cosim test FMU: FMI 2.0 Model Exchange first-order lag with a time event and a step event"
  generationTool="tests/fmus_src" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="lagme"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="1" description="input" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" description="the lag's state: tau y' = k u - y" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(y)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="tau" valueReference="4" description="time constant" causality="parameter" variability="fixed"><Real unit="s" start="0.1" min="1e-9"/></ScalarVariable>
    <ScalarVariable name="t_switch" valueReference="5" description="time event: the gain k goes from 1 to k_after" causality="parameter" variability="fixed"><Real unit="s" start="0.5"/></ScalarVariable>
    <ScalarVariable name="k_after" valueReference="6" description="the gain from t_switch on" causality="parameter" variability="fixed"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="threshold" valueReference="7" description="step event: latched becomes true at the first completed integrator step with y above it" causality="parameter" variability="fixed"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="8" description="the gain now" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="latched" valueReference="9" description="y has been above threshold at a completed integrator step" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2"/><Unknown index="8"/><Unknown index="9"/>
    </Outputs>
    <Derivatives>
      <Unknown index="3"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3"/><Unknown index="8"/><Unknown index="9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
