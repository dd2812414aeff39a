<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="FesStimulator" instantiationToken="{ea9c7dad-393b-1b69-a340-496362da2fe6}" description="HASOMED RehaStim 2 over ScienceMode2's channel list mode: the controller's stimulation (the normalised pulse width of the whole muscle) as the pulse width of a channel at a fixed current, stopped on every fault" generationTool="fes-ilc fmi-boundary 0.1.0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="FesStimulator" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" hasEventMode="false" maxOutputDerivativeOrder="0" canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false" providesEvaluateDiscreteStates="false"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="ms">
      <BaseUnit s="1" factor="0.001"/>
    </Unit>
    <Unit name="us">
      <BaseUnit s="1" factor="1e-6"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Trial boundaries, learning updates and other model events"/>
    <Category name="logStatusWarning" description="Warnings (always logged)"/>
    <Category name="logStatusError" description="Errors (always logged)"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.05"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999999" causality="independent" variability="continuous" description="Simulation time" unit="s"/>
    <String name="port" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="The serial device the RehaStim 2 is on (/dev/ttyUSB0, COM3); opened at fmi2ExitInitializationMode at 460,800 baud, 8 data bits, even parity, 1 stop bit">
      <Start value="/dev/ttyUSB0"/>
    </String>
    <Int32 name="channel" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="The channel (1-8) stimulated with the positive stimulation" min="1" max="8" start="1"/>
    <Int32 name="antagonistChannel" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="The antagonist's channel (1-8), stimulated with the negative stimulation; 0 for none (negative stimulation is then no pulse)" min="0" max="8" start="0"/>
    <Int32 name="current" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="The pulses' current for the session (mA); refused above maxCurrent" min="0" max="130" start="20"/>
    <Int32 name="maxCurrent" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="The clinician's limit on current (mA), at most the device's 130 mA" min="0" max="130" start="40"/>
    <Float64 name="maxPulseWidth" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="The pulse width of stimulation 1, the whole normalised pulse width of the muscle (us, 20 to the device's 500)" unit="us" min="20.0" max="500.0" start="300.0"/>
    <Float64 name="stimulationInterval" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="The main stimulation interval, 1 / pulse frequency (ms, 8 to 1025 in steps of 0.5)" unit="ms" min="8.0" max="1025.0" start="25.0"/>
    <Float64 name="answerTimeout" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="How long the device has to acknowledge a command before the step fails with deviceState 3 (s)" unit="s" min="0.0" max="10.0" start="0.1"/>
    <Float64 name="initTimeout" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="How long the device has to send its Init after the port is opened (s)" unit="s" min="0.0" max="60.0" start="2.0"/>
    <Float64 name="realTimeFactor" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="How many times faster than the wall clock simulated time may reach the device: 1 at a patient; up to 10 only against an emulator. A step that arrives more than 20 ms before its time on the stimulator's own clock (started at the first step) is refused with stimulation stopped; so is one that comes more than 0.75 s after the previous step ended (the device's own watchdog stops it after about 1 s)" min="1.0" max="10.0" start="1.0"/>
    <Float64 name="stimulation" valueReference="10" causality="input" variability="continuous" description="From the controller: the normalised pulse width in [0, 1] (its stimulation with linearisation on, for the whole muscle); pulse width = stimulation x maxPulseWidth, none below the device's 20 us; negative: none, or the antagonist's; beyond 1, or not finite: stimulation stopped and an error" start="0.0"/>
    <Boolean name="enable" valueReference="11" causality="input" variability="discrete" description="The operator's switch: false stops stimulation (StopChannelListMode) at that step; true again starts it anew" start="true"/>
    <Float64 name="pulseWidth" valueReference="20" causality="output" variability="discrete" initial="calculated" description="The pulse width sent to channel by the last step (us)" unit="us"/>
    <Float64 name="antagonistPulseWidth" valueReference="21" causality="output" variability="discrete" initial="calculated" description="The pulse width sent to antagonistChannel by the last step (us)" unit="us"/>
    <Boolean name="stimulating" valueReference="22" causality="output" variability="discrete" initial="calculated" description="Whether the last step sent a pulse width above 0"/>
    <Int32 name="deviceState" valueReference="23" causality="output" variability="discrete" initial="calculated" description="0 ready, 1 stimulating, 2 stopped (enable false, a refused input, fmi2Terminate, fmi2Reset), 3 no answer, 4 electrode error, 5 protocol error, 6 device error (emergency switch, stimulation module), 7 not connected (before fmi2ExitInitializationMode)"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="20" dependencies="" dependenciesKind=""/>
    <Output valueReference="21" dependencies="" dependenciesKind=""/>
    <Output valueReference="22" dependencies="" dependenciesKind=""/>
    <Output valueReference="23" dependencies="" dependenciesKind=""/>
    <InitialUnknown valueReference="20"/>
    <InitialUnknown valueReference="21"/>
    <InitialUnknown valueReference="22"/>
    <InitialUnknown valueReference="23"/>
  </ModelStructure>
</fmiModelDescription>
