<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="FesPlant" instantiationToken="{a111be36-3718-816f-3890-4b9a079914ea}" description="Hill-type muscle, linearised (eq 5.8, the default) or whole (eq 5, muscleModel = 1, with optional fatigue), in series with the arm-robot interaction model (eqs 2-4) of the FES + PULSR rehabilitation scheme" generationTool="fes-ilc fmi-boundary 0.1.0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="FesPlant" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" hasEventMode="false" maxOutputDerivativeOrder="0" canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false" providesEvaluateDiscreteStates="false"/>
  <UnitDefinitions>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000.0"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="mm/s" factor="1000.0"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="Hz">
      <BaseUnit s="-1"/>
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
    <Float64 name="stimulation" valueReference="0" causality="input" variability="continuous" description="W_PD: stimulation from the controller (pulse-width duty, dimensionless), held over each step" start="0.0"/>
    <Boolean name="reset" valueReference="6" causality="input" variability="discrete" description="While true over a step, the arm is returned to rest at the start of the task line by the end of that step (the reset of the reset-test-run trials)" start="false"/>
    <Float64 name="position" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Displacement along the task line (the plant output of eqs 2 and 4), as the robot's encoder measures it: truePosition plus the noise of standard deviation positionNoise (none by default)" unit="m"/>
    <Float64 name="velocity" valueReference="2" causality="output" variability="continuous" initial="calculated" description="Velocity along the task line, as the robot estimates it: trueVelocity plus the noise of standard deviation velocityNoise (none by default)" unit="m/s"/>
    <Float64 name="torque" valueReference="3" causality="output" variability="continuous" initial="calculated" description="T_beta: the muscle torque (eq 5.7 for the linear muscle; eq 5, fitness g(W_PD) F_ma + F_mp, for the Hill muscle)" unit="N.m"/>
    <Float64 name="fitness" valueReference="4" causality="output" variability="continuous" initial="calculated" description="Muscle fitness (Riener and Veltink 1998), which scales the active torque; 1 while fatigue is off"/>
    <Float64 name="activation" valueReference="5" causality="output" variability="continuous" initial="calculated" description="The recruitment curve's output H_irc(W_PD) / a1 (eq 5.2), the fraction of the muscle recruited, over the last step (for the linear muscle, of |W_PD|: what tires it)"/>
    <Float64 name="truePosition" valueReference="7" causality="output" variability="continuous" initial="calculated" description="Displacement along the task line without the sensor's noise (for evaluation: no controller at the rig has it)" unit="m"/>
    <Float64 name="trueVelocity" valueReference="8" causality="output" variability="continuous" initial="calculated" description="Velocity along the task line without the estimate's noise (for evaluation)" unit="m/s"/>
    <Float64 name="patientTorque" valueReference="9" causality="output" variability="continuous" initial="calculated" description="The patient's own torque held over the coming step: the voluntary effort effortTorque sin^2(pi s / effortDuration) at the time s into the trial plus the random torque (0 by default)" unit="N.m"/>
    <Float64 name="m_f" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="Mass of forearm (Table 1)" unit="kg" min="0.0" max="50.0" start="0.84"/>
    <Float64 name="l_f1" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="Length of forearm from the olecranon joint to the forearm centre of gravity (Table 1)" unit="m" min="0.0" max="2.0" start="0.203"/>
    <Float64 name="l_f2" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="Length of forearm from the centre of gravity to the thumb web (Table 1)" unit="m" min="0.0" max="2.0" start="0.203"/>
    <Float64 name="l_u1" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="Length of upper arm from the shoulder joint to its centre of gravity (Table 1; not used by eq 3)" unit="m" min="0.0" max="2.0" start="0.154"/>
    <Float64 name="l_u2" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="Length of upper arm from its centre of gravity to the olecranon (Table 1; not used by eq 3)" unit="m" min="0.0" max="2.0" start="0.154"/>
    <Float64 name="I_f" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="Inertia of forearm (Table 1)" unit="kg.m2" min="0.0" max="10.0" start="0.12"/>
    <Float64 name="I_e" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="Moment of forearm (Table 1)" unit="kg.m2" min="0.0" max="10.0" start="0.15"/>
    <Float64 name="gamma" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="Constrained forearm elevation angle (Table 1)" unit="rad" min="-6.283185307179586" max="6.283185307179586" start="1.0472"/>
    <Float64 name="elbowAngle" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="Elbow angle at which eq 3's c_f is evaluated" unit="rad" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
    <Float64 name="K_M2" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="Robot end-effector virtual mass gain; the default makes b_a3 + K_M2 = 0.5571 (eq 4)" unit="kg.m2" min="-10.0" max="10.0" start="0.20248500552452275"/>
    <Float64 name="K_B2" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="Robot end-effector virtual damping gain; the default 5.78 is eq 4's" unit="N.m.s" min="0.0" max="1000.0" start="5.78"/>
    <Float64 name="wn" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="Muscle natural frequency; the default sqrt(7.129) is eq 5.8's" unit="rad/s" min="0.0" max="1000.0" start="2.6700187265260893"/>
    <Float64 name="zeta" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="Muscle damping ratio; the default 1 gives eq 5.8's 5.34 = 2 zeta wn" min="0.0" max="100.0" start="1.0"/>
    <Float64 name="a1" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="Recruitment curve asymptote a1 of eq 5.2, the largest isometric torque (illustrative: the paper gives no value; 2 N.m)" unit="N.m" min="0.0" max="1000.0" start="2.0"/>
    <Float64 name="a2" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="Recruitment curve rate a2 of eq 5.2 per unit normalised pulse width (illustrative: chosen so that a1 a2 / (1 + a3) F_ma(0) = 1, eq 5.8's static gain at rest)" min="0.0" max="700.0" start="2.5008192517672923"/>
    <Float64 name="a3" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="Recruitment curve shape a3 of eq 5.2 (&gt; -1; &gt; 1 is a sigmoid with its inflection at ln(a3) / a2; illustrative: 4)" min="-1.0" max="1000000.0" start="4.0"/>
    <Float64 name="forceVelocityGain" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="Eq 5.4's 0.54 (F_ma = gain atan(slope v + shift) + offset; the paper, from its ref 24)" min="-100.0" max="100.0" start="0.54"/>
    <Float64 name="forceVelocitySlope" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="Eq 5.4's 5.69" min="-1000.0" max="1000.0" start="5.69"/>
    <Float64 name="forceVelocityShift" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="Eq 5.4's 0.51" min="-100.0" max="100.0" start="0.51"/>
    <Float64 name="forceVelocityOffset" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="Eq 5.4's 0.745" min="-100.0" max="100.0" start="0.745"/>
    <Float64 name="maxVelocity" valueReference="47" causality="parameter" variability="fixed" initial="exact" description="Arm velocity along the task line at which the muscle shortens at its maximum velocity; eq 5.4's v = -velocity / maxVelocity (illustrative: 1 m/s)" unit="m/s" min="0.0" max="1000.0" start="1.0"/>
    <Float64 name="epsilon" valueReference="48" causality="parameter" variability="fixed" initial="exact" description="Shape factor epsilon of the force-length relation, eq 5.5 (sqrt(0.45): Thelen 2003's exp(-(l - 1)^2 / 0.45))" min="0.0" max="100.0" start="0.6708203932499369"/>
    <Float64 name="restLength" valueReference="49" causality="parameter" variability="fixed" initial="exact" description="Muscle length at the start of the task line; eq 5.5's l = (restLength - position) / maxLength (illustrative: 0.44 m)" unit="m" min="-100.0" max="100.0" start="0.44"/>
    <Float64 name="maxLength" valueReference="50" causality="parameter" variability="fixed" initial="exact" description="Muscle length at which eq 5.5 peaks, which normalises the length (illustrative: 0.3 m)" unit="m" min="0.0" max="100.0" start="0.3"/>
    <Float64 name="passiveTorque" valueReference="51" causality="parameter" variability="fixed" initial="exact" description="The torque F_mp = 1 stands for in eq 5 (the paper adds F_mp unscaled; 0: no passive torque, a relaxed muscle holds the arm still)" unit="N.m" min="-1000.0" max="1000.0" start="0.0"/>
    <Float64 name="b_a3" valueReference="30" causality="calculatedParameter" variability="fixed" initial="calculated" description="Eq 3: m_f l_f1^2 + I_f + I_e (sin gamma / (1 - cos^2 elbowAngle cos^2 gamma))^2" unit="kg.m2"/>
    <Float64 name="inertia" valueReference="31" causality="calculatedParameter" variability="fixed" initial="calculated" description="Total inertia b_a3 + K_M2, the s^2 coefficient of eq 2 (0.5571 in eq 4)" unit="kg.m2"/>
    <Int32 name="muscleModel" valueReference="60" causality="parameter" variability="fixed" initial="exact" description="0: the linearised muscle of eq 5.8 (the paper's, the default); 1: the Hill-type muscle of eq 5 (eqs 5.1 to 5.5), whose stimulation is the normalised pulse width in [0, 1]" min="0" max="1" start="0"/>
    <Boolean name="fatigue" valueReference="61" causality="parameter" variability="fixed" initial="exact" description="Muscle fatigue on: a fitness state scales the active torque, falling while the muscle is activated and recovering at rest (Riener and Veltink 1998); not reset by the reset input" start="false"/>
    <Float64 name="minimumFitness" valueReference="62" causality="parameter" variability="fixed" initial="exact" description="Fitness of a fully fatigued muscle (0.2, as cocofest's Riener-Veltink model)" min="0.0" max="1.0" start="0.2"/>
    <Float64 name="fatigueTimeConstant" valueReference="63" causality="parameter" variability="fixed" initial="exact" description="Time constant of fatigue under full activation (30 s, as cocofest's Riener-Veltink model)" unit="s" min="0.0" start="30.0"/>
    <Float64 name="recoveryTimeConstant" valueReference="64" causality="parameter" variability="fixed" initial="exact" description="Time constant of recovery at rest (50 s, as cocofest's Riener-Veltink model)" unit="s" min="0.0" start="50.0"/>
    <Float64 name="initialFitness" valueReference="65" causality="parameter" variability="fixed" initial="exact" description="Fitness at the start of the simulation (with fatigue on)" min="0.0" max="1.0" start="1.0"/>
    <Float64 name="positionNoise" valueReference="66" causality="parameter" variability="fixed" initial="exact" description="Standard deviation of the white Gaussian noise added to the position output at every communication point (0: a perfect encoder, the default)" unit="m" min="0.0" max="1.0" start="0.0"/>
    <Float64 name="velocityNoise" valueReference="67" causality="parameter" variability="fixed" initial="exact" description="Standard deviation of the white Gaussian noise added to the velocity output at every communication point (0: a perfect estimate, the default)" unit="m/s" min="0.0" max="10.0" start="0.0"/>
    <Int32 name="noiseSeed" valueReference="68" causality="parameter" variability="fixed" initial="exact" description="Seed of the random generator (ChaCha8) of the sensor noise and the random torque: the same seed gives the same numbers on every platform and in both FMI versions" start="1"/>
    <Float64 name="effortTorque" valueReference="69" causality="parameter" variability="fixed" initial="exact" description="Peak of the patient's voluntary torque, the same in every trial: effortTorque sin^2(pi s / effortDuration) at the time s into the trial; positive pushes forward along the task line (with the stimulated muscle), negative resists (0: none, the default)" unit="N.m" min="-10.0" max="10.0" start="0.0"/>
    <Float64 name="effortDuration" valueReference="70" causality="parameter" variability="fixed" initial="exact" description="Duration of the voluntary effort's rise and fall in each trial (the paper's trial: 10 s); after it, no effort" unit="s" min="0.0" start="10.0"/>
    <Float64 name="disturbanceTorque" valueReference="71" causality="parameter" variability="fixed" initial="exact" description="Stationary standard deviation of the random torque, a first-order Gauss-Markov process new in every trial (0: none, the default)" unit="N.m" min="0.0" max="10.0" start="0.0"/>
    <Float64 name="disturbanceBandwidth" valueReference="72" causality="parameter" variability="fixed" initial="exact" description="Corner frequency of the random torque (its spectrum falls by half at this frequency)" unit="Hz" min="0.0" start="1.0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="" dependenciesKind=""/>
    <Output valueReference="2" dependencies="" dependenciesKind=""/>
    <Output valueReference="3" dependencies="" dependenciesKind=""/>
    <Output valueReference="4" dependencies="" dependenciesKind=""/>
    <Output valueReference="5" dependencies="" dependenciesKind=""/>
    <Output valueReference="7" dependencies="" dependenciesKind=""/>
    <Output valueReference="8" dependencies="" dependenciesKind=""/>
    <Output valueReference="9" dependencies="" dependenciesKind=""/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
  </ModelStructure>
</fmiModelDescription>
