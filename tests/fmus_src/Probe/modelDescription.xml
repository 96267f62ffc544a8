<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Probe" guid="{5b1d7c1e-0e55-4c1b-9a55-0d2e6f3a9b17}"
  description="vsj-cosim test FMU: feedthrough of every FMI 2.0 type, failure / termination / NaN at set times"
  generationTool="tests/fmus_src" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="probe" canHandleVariableCommunicationStepSize="false"/>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u_real" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u_int" valueReference="1" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="u_bool" valueReference="2" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="u_str" valueReference="3" causality="input" variability="discrete"><String start=""/></ScalarVariable>
    <ScalarVariable name="y_real" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="y_int" valueReference="5" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="y_bool" valueReference="6" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="y_str" valueReference="7" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
    <ScalarVariable name="ramp" valueReference="8" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fail_time" valueReference="9" causality="parameter" variability="fixed"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="terminate_time" valueReference="10" causality="parameter" variability="fixed"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="nan_time" valueReference="11" causality="parameter" variability="fixed"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="crash_time" valueReference="12" causality="parameter" variability="fixed"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="crash_how" valueReference="13" causality="parameter" variability="fixed" description="at crash_time: 0 raise(SIGSEGV), 1 abort(), 2 exit(3), 3 a write through a null pointer"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5"/><Unknown index="6"/><Unknown index="7"/><Unknown index="8"/><Unknown index="9"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
