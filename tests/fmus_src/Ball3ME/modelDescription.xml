<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Ball3ME" instantiationToken="{7e2b9c41-3d5a-4f60-8b1e-9a0c2d4f6e13}"
  description="vsj-cosim test FMU: FMI 3.0 Model Exchange bouncing ball (a state event per impact)" generationTool="tests/fmus_src">
  <ModelExchange modelIdentifier="ball3me"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01" tolerance="1e-6"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="1" description="height above the floor" causality="output" variability="continuous" initial="exact" unit="m" start="1"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" unit="m/s" derivative="1"/>
    <Float64 name="v" valueReference="3" description="vertical velocity, up positive" causality="output" variability="continuous" initial="exact" unit="m/s" start="0"/>
    <Float64 name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated" unit="m/s2" derivative="3"/>
    <Float64 name="g" valueReference="5" description="gravity" causality="parameter" variability="fixed" unit="m/s2" start="9.81" min="0"/>
    <Float64 name="e" valueReference="6" description="coefficient of restitution" causality="parameter" variability="tunable" start="0.7" min="0" max="1"/>
    <Float64 name="v_min" valueReference="7" description="slowest rebound; slower ones leave the ball at rest" causality="parameter" variability="fixed" unit="m/s" start="1e-3" min="0"/>
    <Int32 name="bounces" valueReference="8" description="impacts so far" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="max_bounces" valueReference="9" description="the impact that reaches it ends the run" causality="parameter" variability="fixed" start="1000000" min="1"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="3"/>
    <Output valueReference="8"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="4"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="4"/>
    <EventIndicator valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
