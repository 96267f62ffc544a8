<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Types3" instantiationToken="{3d1c6a52-7f0e-4c8b-a9d3-5e2b71f04c96}"
  description="vsj-cosim test FMU: every FMI 3.0 scalar type fed through" generationTool="tests/fmus_src">
  <CoSimulation modelIdentifier="types3" canHandleVariableCommunicationStepSize="false"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u_f64" valueReference="1" causality="input" start="0"/>
    <Float32 name="u_f32" valueReference="2" causality="input" variability="discrete" start="0"/>
    <Int8 name="u_i8" valueReference="3" causality="input" variability="discrete" start="0"/>
    <UInt8 name="u_u8" valueReference="4" causality="input" variability="discrete" start="0"/>
    <Int16 name="u_i16" valueReference="5" causality="input" variability="discrete" start="0"/>
    <UInt16 name="u_u16" valueReference="6" causality="input" variability="discrete" start="0"/>
    <Int32 name="u_i32" valueReference="7" causality="input" variability="discrete" start="0"/>
    <UInt32 name="u_u32" valueReference="8" causality="input" variability="discrete" start="0"/>
    <Int64 name="u_i64" valueReference="9" causality="input" variability="discrete" start="0"/>
    <UInt64 name="u_u64" valueReference="10" causality="input" variability="discrete" start="0"/>
    <Boolean name="u_bool" valueReference="11" causality="input" variability="discrete" start="false"/>
    <Float64 name="y_f64" valueReference="101" causality="output"/>
    <Float32 name="y_f32" valueReference="102" causality="output" variability="discrete"/>
    <Int8 name="y_i8" valueReference="103" causality="output" variability="discrete"/>
    <UInt8 name="y_u8" valueReference="104" causality="output" variability="discrete"/>
    <Int16 name="y_i16" valueReference="105" causality="output" variability="discrete"/>
    <UInt16 name="y_u16" valueReference="106" causality="output" variability="discrete"/>
    <Int32 name="y_i32" valueReference="107" causality="output" variability="discrete"/>
    <UInt32 name="y_u32" valueReference="108" causality="output" variability="discrete"/>
    <Int64 name="y_i64" valueReference="109" causality="output" variability="discrete"/>
    <UInt64 name="y_u64" valueReference="110" causality="output" variability="discrete"/>
    <Boolean name="y_bool" valueReference="111" causality="output" variability="discrete"/>
    <Float64 name="terminate_time" valueReference="200" causality="parameter" variability="fixed" start="1e300"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="101"/>
    <Output valueReference="102"/>
    <Output valueReference="103"/>
    <Output valueReference="104"/>
    <Output valueReference="105"/>
    <Output valueReference="106"/>
    <Output valueReference="107"/>
    <Output valueReference="108"/>
    <Output valueReference="109"/>
    <Output valueReference="110"/>
    <Output valueReference="111"/>
  </ModelStructure>
</fmiModelDescription>
