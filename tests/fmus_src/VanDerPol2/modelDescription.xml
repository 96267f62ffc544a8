<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="VanDerPol2" guid="{9c3f5a28-1e7d-4b60-8a2f-6d4e0b7c1f35}"
  description="vsj-cosim test FMU: FMI 2.0 Van der Pol oscillator with Model Exchange and Co-Simulation (fixed-step RK4)"
  generationTool="tests/fmus_src" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="vanderpol2"/>
  <CoSimulation modelIdentifier="vanderpol2" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="20" stepSize="0.01" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="x0" valueReference="1" description="position" causality="output" variability="continuous" initial="exact"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="der(x0)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="x1" valueReference="3" description="velocity" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x1)" valueReference="4" causality="local" variability="continuous" initial="calculated"><Real derivative="3"/></ScalarVariable>
    <ScalarVariable name="mu" valueReference="5" description="damping: x1' = mu (1 - x0^2) x1 - x0" causality="parameter" variability="fixed"><Real start="1" min="0"/></ScalarVariable>
    <ScalarVariable name="substeps" valueReference="6" description="Co-Simulation only: RK4 steps per doStep" causality="parameter" variability="fixed"><Integer start="100" min="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/><Unknown index="3"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2"/><Unknown index="4"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2"/><Unknown index="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
