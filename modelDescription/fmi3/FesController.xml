<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="FesController" instantiationToken="{6e12797c-ab83-d65b-91b2-2057f5ba7fc4}" description="Lead/PD feedback (eqs 6-8), P-ILC feed-forward (eq 10) and learning velocity constraint (D-ILC + bounded error algorithm + SAT, eqs 15-19) over repeated trials of a straight-line task (eqs 20-22)" generationTool="fes-ilc fmi-boundary 0.1.0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="FesController" canHandleVariableCommunicationStepSize="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" hasEventMode="false" maxOutputDerivativeOrder="0" canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false" providesEvaluateDiscreteStates="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000.0"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="mm/s" factor="1000.0"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="Hz">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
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
    <Unit name="N.m.s">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Trial boundaries, learning updates and other model events"/>
    <Category name="logStatusWarning" description="Warnings (always logged)"/>
    <Category name="logStatusError" description="Errors (always logged)"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="160.8" stepSize="0.05"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999999" causality="independent" variability="continuous" description="Simulation time" unit="s"/>
    <Float64 name="position" valueReference="0" causality="input" variability="continuous" description="Plant displacement along the task line (y_k)" unit="m" start="0.0"/>
    <Float64 name="velocity" valueReference="1" causality="input" variability="continuous" description="Plant velocity along the task line; its magnitude is the resultant velocity r_i of eqs 15-17" unit="m/s" start="0.0"/>
    <Float64 name="stimulation" valueReference="10" causality="output" variability="continuous" initial="calculated" description="To the muscle: W_PD, the PD output after SAT (eq 19) clamped to +-maxStimulation, 0 after an error and during a rest; with linearisation on, the normalised pulse width in [0, min(1, maxStimulation)] that the nominal Hill muscle turns into W_PD (eq 5.6)"/>
    <Float64 name="pdOutput" valueReference="11" causality="output" variability="continuous" initial="calculated" description="u_pd: the lead/PD output before SAT"/>
    <Float64 name="reference" valueReference="12" causality="output" variability="continuous" initial="calculated" description="y_d: the reference displacement along the task line" unit="m"/>
    <Float64 name="learnedOffset" valueReference="13" causality="output" variability="continuous" initial="calculated" description="U_k: the P-ILC feed-forward added to the reference of the feedback loop" unit="m"/>
    <Float64 name="constraint" valueReference="14" causality="output" variability="discrete" initial="calculated" description="V: the SAT level on the PD output in force (maxStimulation while no constraint is applied)"/>
    <Boolean name="constraintApplied" valueReference="15" causality="output" variability="discrete" initial="calculated" description="Whether the learning velocity constraint's SAT is applied in this trial"/>
    <Int32 name="trial" valueReference="16" causality="output" variability="discrete" initial="calculated" description="Index of the current trial, from 0"/>
    <Boolean name="resetPlant" valueReference="17" causality="output" variability="discrete" initial="calculated" description="True during the last step of each trial, in which the plant must return to rest, and through the rest that follows it (restDuration)"/>
    <Float64 name="identifiedVelocityLimit" valueReference="18" causality="output" variability="discrete" initial="calculated" description="r_max: the patient-specific maximum velocity (identified in trial 0 or given); 0 until known" unit="m/s"/>
    <Float64 name="initialConstraint" valueReference="19" causality="output" variability="discrete" initial="calculated" description="V_0: the initial constraint (peak |PD output| of trial 0, or given); 0 until known"/>
    <Float64 name="referenceX" valueReference="20" causality="output" variability="continuous" initial="calculated" description="Task-plane x of the reference point" unit="m"/>
    <Float64 name="referenceY" valueReference="21" causality="output" variability="continuous" initial="calculated" description="Task-plane y of the reference point" unit="m"/>
    <Float64 name="plantX" valueReference="22" causality="output" variability="continuous" initial="calculated" description="Task-plane x of the plant's point on the line" unit="m"/>
    <Float64 name="plantY" valueReference="23" causality="output" variability="continuous" initial="calculated" description="Task-plane y of the plant's point on the line" unit="m"/>
    <Float64 name="torqueDemand" valueReference="24" causality="output" variability="continuous" initial="calculated" description="W_PD: the PD output after SAT and the +-maxStimulation limit, the torque asked of the (linearised) muscle; equals stimulation while linearisation is off" unit="N.m"/>
    <Int32 name="identificationStatus" valueReference="40" causality="output" variability="discrete" initial="calculated" description="The controller's own identification of the patient (identifyPatient): 0 not yet (it is fitted during trial 1 and published at its end), 1 identified (the identified* outputs hold the estimates and their 95 % intervals), 2 trial 0 could not identify the patient (logged with the reason; the previous model is kept)"/>
    <Float64 name="identifiedInertia" valueReference="41" causality="output" variability="discrete" initial="calculated" description="The patient's the total inertia b_a3 + K_M2, identified from trial 0 by the controller (identifyPatient; 0 until identificationStatus is 1)" unit="kg.m2"/>
    <Float64 name="identifiedInertiaLow" valueReference="45" causality="output" variability="discrete" initial="calculated" description="The low end of the 95 % interval of identifiedInertia" unit="kg.m2"/>
    <Float64 name="identifiedInertiaHigh" valueReference="49" causality="output" variability="discrete" initial="calculated" description="The high end of the 95 % interval of identifiedInertia" unit="kg.m2"/>
    <Float64 name="identifiedK_B2" valueReference="42" causality="output" variability="discrete" initial="calculated" description="The patient's K_B2, identified from trial 0 by the controller (identifyPatient; 0 until identificationStatus is 1)" unit="N.m.s"/>
    <Float64 name="identifiedK_B2Low" valueReference="46" causality="output" variability="discrete" initial="calculated" description="The low end of the 95 % interval of identifiedK_B2" unit="N.m.s"/>
    <Float64 name="identifiedK_B2High" valueReference="50" causality="output" variability="discrete" initial="calculated" description="The high end of the 95 % interval of identifiedK_B2" unit="N.m.s"/>
    <Float64 name="identifiedWn" valueReference="43" causality="output" variability="discrete" initial="calculated" description="The patient's wn, identified from trial 0 by the controller (identifyPatient; 0 until identificationStatus is 1)" unit="rad/s"/>
    <Float64 name="identifiedWnLow" valueReference="47" causality="output" variability="discrete" initial="calculated" description="The low end of the 95 % interval of identifiedWn" unit="rad/s"/>
    <Float64 name="identifiedWnHigh" valueReference="51" causality="output" variability="discrete" initial="calculated" description="The high end of the 95 % interval of identifiedWn" unit="rad/s"/>
    <Float64 name="identifiedZeta" valueReference="44" causality="output" variability="discrete" initial="calculated" description="The patient's zeta, identified from trial 0 by the controller (identifyPatient; 0 until identificationStatus is 1)"/>
    <Float64 name="identifiedZetaLow" valueReference="48" causality="output" variability="discrete" initial="calculated" description="The low end of the 95 % interval of identifiedZeta"/>
    <Float64 name="identifiedZetaHigh" valueReference="52" causality="output" variability="discrete" initial="calculated" description="The high end of the 95 % interval of identifiedZeta"/>
    <Boolean name="velocityStopped" valueReference="26" causality="output" variability="discrete" initial="calculated" description="True from the point whose measured |velocity| exceeded velocityStopLimit on: the stimulation is 0 for the rest of the run (logged with the time); false while velocityStopLimit is 0"/>
    <Boolean name="resting" valueReference="25" causality="output" variability="discrete" initial="calculated" description="True during the rest after a trial's reset step (restDuration): no stimulation, the muscle recovers; not part of the trial's metrics"/>
    <UInt64 name="samplesPerTrial" valueReference="30" causality="structuralParameter" variability="fixed" initial="exact" description="FMI 3.0: the samples of a trial, S + 1 = trialDuration / communicationStep + 1 (201 by default): the size of the arrays below; it must agree with trialDuration and communicationStep (checked at fmi3ExitInitializationMode)" min="2" max="1000001" start="201"/>
    <Float64 name="trialLearnedOffset" valueReference="31" causality="output" variability="discrete" initial="calculated" description="FMI 3.0: U over the samples of the trial in progress; after a trial's reset step, the U learned for the next trial. Read it after the last trial of a session and give it to the next session's initialLearnedOffset to carry the learning on" unit="m">
      <Dimension valueReference="30"/>
    </Float64>
    <Float64 name="trialConstraint" valueReference="32" causality="output" variability="discrete" initial="calculated" description="FMI 3.0: V over the trial's samples (the peak rule's level at every sample); 0 until the constraint is known (mode 2, after trial 0). Carried on through initialConstraintProfile, with identifiedVelocityLimit as velocityLimit">
      <Dimension valueReference="30"/>
    </Float64>
    <Float64 name="initialLearnedOffset" valueReference="130" causality="parameter" variability="fixed" initial="exact" description="FMI 3.0: U_0, the learned offset of the first trial (a previous session's trialLearnedOffset); zeros by default (the paper's start)" unit="m" min="-10.0" max="10.0" start="0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0">
      <Dimension valueReference="30"/>
    </Float64>
    <Float64 name="initialConstraintProfile" valueReference="131" causality="parameter" variability="fixed" initial="exact" description="FMI 3.0: V_0 over the samples (a previous session's trialConstraint); all zeros (the default): none, V_0 identified in trial 0 or initialConstraintGiven. When given, velocityLimit must be given too" min="0.0" start="0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0">
      <Dimension valueReference="30"/>
    </Float64>
    <Int32 name="mode" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="0: PD only; 1: PD + P-ILC; 2: PD + P-ILC + learning velocity constraint" min="0" max="2" start="2"/>
    <Float64 name="Kp" valueReference="101" causality="parameter" variability="fixed" initial="exact" description="Proportional gain of the lead compensator (eq 6); 10 from eq 9" min="0.0" start="10.0"/>
    <Float64 name="Kd" valueReference="102" causality="parameter" variability="fixed" initial="exact" description="Derivative gain; tau = Kd/Kp (eq 7); 2 from eq 9" min="0.0" start="2.0"/>
    <Float64 name="varpi" valueReference="103" causality="parameter" variability="fixed" initial="exact" description="Lead ratio 0 &lt; varpi &lt; 1 (eq 7); 0.05 from eq 9" min="0.0" max="1.0" start="0.05"/>
    <Int32 name="leadDiscretisation" valueReference="104" causality="parameter" variability="fixed" initial="exact" description="0: bilinear (Tustin) at the communication step; 1: exact zero-order hold" min="0" max="1" start="0"/>
    <Float64 name="L" valueReference="105" causality="parameter" variability="fixed" initial="exact" description="P-ILC proportional learning gain (eq 10)" min="0.0" max="2.0" start="0.1"/>
    <Int32 name="qFilter" valueReference="106" causality="parameter" variability="fixed" initial="exact" description="Q of eq 10: 0 none (Q = 1); 1 causal first-order low-pass (eq 13); 2 zero-phase (forward-backward)" min="0" max="2" start="0"/>
    <Float64 name="qCutoff" valueReference="107" causality="parameter" variability="fixed" initial="exact" description="Cutoff of the Q filter (eq 12: 0.40 Hz)" unit="Hz" min="0.0" start="0.4"/>
    <Int32 name="phaseLead" valueReference="108" causality="parameter" variability="fixed" initial="exact" description="m: learn from e_k(t + m h) (phase-lead ILC, the paper's ref 14); default 0" min="0" start="0"/>
    <Int32 name="constraintUpdate" valueReference="109" causality="parameter" variability="fixed" initial="exact" description="Update of V: 0 peak (scalar, tightens when violated); 1 paper (eqs 15, 17, 18 as printed)" min="0" max="1" start="0"/>
    <Float64 name="psi" valueReference="110" causality="parameter" variability="fixed" initial="exact" description="Slow derivative learning gain psi of eq 15 (the paper gives none)" min="0.0" start="10.0"/>
    <Float64 name="velocityLimit" valueReference="111" causality="parameter" variability="fixed" initial="exact" description="r_max; 0 identifies it as the peak |velocity| of trial 0 under PD alone" unit="m/s" min="0.0" start="0.0"/>
    <Float64 name="initialConstraintGiven" valueReference="112" causality="parameter" variability="fixed" initial="exact" description="V_0; 0 identifies it as the peak |PD output| of trial 0" min="0.0" start="0.0"/>
    <Float64 name="maxStimulation" valueReference="113" causality="parameter" variability="fixed" initial="exact" description="Hard limit on |stimulation|: what the stimulator may ever deliver" min="0.0" start="5.0"/>
    <Float64 name="trialDuration" valueReference="114" causality="parameter" variability="fixed" initial="exact" description="Duration of the task in each trial (a trial lasts trialDuration + communicationStep)" unit="s" min="0.0" start="10.0"/>
    <Float64 name="communicationStep" valueReference="115" causality="parameter" variability="fixed" initial="exact" description="The fixed communication step h the controller runs at; must divide trialDuration" unit="s" min="0.0" start="0.05"/>
    <Float64 name="startX" valueReference="116" causality="parameter" variability="fixed" initial="exact" description="Task-plane x of the line's start point (eqs 20-22)" unit="m" min="-10.0" max="10.0" start="0.0"/>
    <Float64 name="startY" valueReference="117" causality="parameter" variability="fixed" initial="exact" description="Task-plane y of the line's start point" unit="m" min="-10.0" max="10.0" start="0.1"/>
    <Float64 name="endX" valueReference="118" causality="parameter" variability="fixed" initial="exact" description="Task-plane x of the line's end point" unit="m" min="-10.0" max="10.0" start="0.2"/>
    <Float64 name="endY" valueReference="119" causality="parameter" variability="fixed" initial="exact" description="Task-plane y of the line's end point" unit="m" min="-10.0" max="10.0" start="0.3"/>
    <Int32 name="referenceProfile" valueReference="120" causality="parameter" variability="fixed" initial="exact" description="0: constant velocity (ramp); 1: minimum jerk" min="0" max="1" start="0"/>
    <Int32 name="feedthrough" valueReference="121" causality="parameter" variability="fixed" initial="exact" description="When stimulation is computed. 0 direct: from position at the same communication point (the paper's loop; needs a master that orders the exchange by the declared dependency). 1 predicted: at the end of fmi2DoStep, from the inputs of the step's start and a one-step position prediction by the plantModel.* parameters (ordering-independent; equal to 0 with the nominal model). 2 delayed: at the end of fmi2DoStep, the output for the inputs of the step's start (ordering-independent; a one-sample computation delay)" min="0" max="2" start="0"/>
    <Int32 name="learningLaw" valueReference="122" causality="parameter" variability="fixed" initial="exact" description="The learning law between trials (mode &gt;= 1). 0 P-ILC (eq 10, the paper's); 1 norm-optimal ILC: dU minimises errorWeight |e_next|^2 + changeWeight |dU|^2 + stimulationChangeWeight |G_s dU|^2 over the lifted (trial-long) model of the nominal loop (plantModel.*); 2 gradient ILC: dU = gradientStep G^T e; 3 the norm-optimal objective subject to |stimulation| &lt;= maxStimulation and |velocity| &lt;= velocityLimit (else trial 0's peak), predicted by the lifted model, a quadratic programme solved by a dual active-set method on a Hessian factored once. 1 to 3 need feedthrough 0 or 1" min="0" max="3" start="0"/>
    <Float64 name="errorWeight" valueReference="123" causality="parameter" variability="fixed" initial="exact" description="q: weight of the next trial's predicted tracking error (learningLaw 1 and 3)" min="0.0" start="1.0"/>
    <Float64 name="changeWeight" valueReference="124" causality="parameter" variability="fixed" initial="exact" description="r: weight of the change of the learned offset (learningLaw 1 and 3; 1/m2 relative to errorWeight)" min="0.0" start="1e-5"/>
    <Float64 name="stimulationChangeWeight" valueReference="125" causality="parameter" variability="fixed" initial="exact" description="s: weight of the change of the stimulation it asks for (learningLaw 1 and 3)" min="0.0" start="0.0001"/>
    <Float64 name="gradientStep" valueReference="126" causality="parameter" variability="fixed" initial="exact" description="beta: the gradient law's step (learningLaw 2); monotonic below 2 / sigma_max(G)^2 (fes-ilc convergence)" min="0.0" start="1.0"/>
    <Boolean name="linearisation" valueReference="127" causality="parameter" variability="fixed" initial="exact" description="The inverse-dynamics linearisation of eq 5.6 after SAT: stimulation = H_irc^-1((W_PD - F_mp) / F_ma) with the nominal model's Hill parameters (plantModel.a1 ... plantModel.passiveTorque) at the measured position and velocity, for a Hill plant (muscleModel = 1)" start="false"/>
    <Float64 name="restDuration" valueReference="128" causality="parameter" variability="fixed" initial="exact" description="Rest after each trial's reset step (a whole number of communication steps): stimulation 0, resetPlant held, the muscle recovers; 0 (the default) is the paper's sequence" unit="s" min="0.0" start="0.0"/>
    <Float64 name="updateDeadline" valueReference="129" causality="parameter" variability="fixed" initial="exact" description="The wall-clock time a constrained update (learningLaw 3) may take before it is left for the next trial, logged (s); 0 (the default): none, only the counted work budget of 2 million multiply-adds, so that results are the same on every machine. At the rig: 5 % of h" unit="s" min="0.0" start="0.0"/>
    <Float64 name="identificationExcitation" valueReference="132" causality="parameter" variability="fixed" initial="exact" description="RMS of a multisine added to the torque demand in the first trial only (after SAT, before the +-maxStimulation limit), so that the trial identifies the patient (fes-ilc identify): 12 sines from excitationLowestFrequency to 16 rad/s, log-spaced, Schroeder phases, each of amplitude identificationExcitation / sqrt(6), faded in and out over the first and last second; 0 (the default): none, the paper's trial 1" min="0.0" max="10.0" start="0.0"/>
    <Float64 name="excitationLowestFrequency" valueReference="133" causality="parameter" variability="fixed" initial="exact" description="The lowest frequency of the first trial's multisine (identificationExcitation); the highest is 16 rad/s" unit="rad/s" min="0.0" max="16.0" start="0.5"/>
    <Boolean name="identifyPatient" valueReference="135" causality="parameter" variability="fixed" initial="exact" description="The controller identifies the patient's linear model (inertia, K_B2, wn, zeta) from trial 0 by itself, as fes-ilc identify does from its record: the fit runs on a thread of its own during trial 1 and is published at trial 1's end (identificationStatus and the identified* outputs, and the log); run trial 0 with identificationExcitation" start="false"/>
    <Float64 name="excitationVelocityLimit" valueReference="134" causality="parameter" variability="fixed" initial="exact" description="The safe velocity of the first trial's excitation: the excitation is scaled by 1 - |velocity| / excitationVelocityLimit at each point (the measured velocity), and from the first point whose |velocity| exceeds the limit it stops for the rest of the trial (the PD goes on); 0.1 m/s, 3.5 times the paper's reference speed" unit="m/s" min="0.0" start="0.1"/>
    <Float64 name="velocityStopLimit" valueReference="136" causality="parameter" variability="fixed" initial="exact" description="A safety stop: from the first point whose measured |velocity| exceeds this (m/s), in any trial, the stimulation is 0 for the rest of the run (velocityStopped; logged), whatever the law or the excitation ask; a non-finite measured velocity trips it too. 0 (the default): no stop, the paper's controller. The arm then coasts to rest through its damping and the muscle's decay, so the true peak exceeds the limit by what the patient's muscle still delivers (measured in the README)" unit="m/s" min="0.0" start="0.0"/>
    <Int32 name="learningModel" valueReference="137" causality="parameter" variability="fixed" initial="exact" description="The model the model-based laws (learningLaw 1 and 3) learn with. 0 (the default): the nominal plantModel.*. 1: the patient at hand: identified from trial 0 (run it with identificationExcitation) on a thread during trial 1, then fitted again after every trial from the last 4 trials; each fit's patient rebuilds the lifted model, published at the next trial's end (never waited for at the rig). The update is taken with a step: 0.5 on the nominal model (before the first identification; the constrained law takes no change then, and those trials are PD alone), then 1 - floor^2 / mean(e^2), at least 0.1, where floor^2 is half the mean square of what the model failed to predict of this trial's error (noise, random torque, the model's error), so that the noise does not accumulate in the learned offset. Trial 0's excitation is taken out of what is learned from. The identified* outputs show the model in force. Needs mode &gt;= 1 and learningLaw 1 or 3" min="0" max="1" start="0"/>
    <Float64 name="learningStep" valueReference="138" causality="output" variability="discrete" initial="calculated" description="learningModel 1: the step the last trial boundary's update was taken with (0.5 on the nominal model, then within [0.1, 1]; see learningModel); 0 before the first update and when no change was taken (a constrained update not solved within its budget, a trial without learning)"/>
    <Boolean name="fitBeforeUpdate" valueReference="140" causality="parameter" variability="fixed" initial="exact" description="learningModel 1: the update at the end of trial k is made with the patient's model fitted to the trials up to k itself (false, the default: the fit of the trials up to k - 1, which had all of trial k to finish on its thread). Offline (updateDeadline 0) the fit is waited for at the reset step. At the rig (updateDeadline &gt; 0, which then needs restDuration &gt; 0) the fit runs on its thread during the rest and the update is taken at the first rest point at which it is finished; at the rest's last point, if it is not, with the model in force: the trial never waits. The first update is then on the patient identified from trial 0, with the cautious step 0.5, and the constrained law takes it too" start="false"/>
    <Float64 name="velocityBound" valueReference="139" causality="output" variability="discrete" initial="calculated" description="learningLaw 3: the velocity bound the constrained law keeps the predicted |velocity| under: velocityLimit, or the peak |velocity| of trial 0 (its excitation's response taken out); with learningModel 1, the largest measured peak |velocity| of the trials before the first change taken (trial 0 with its excitation, then PD alone: the paper's r_max); 0 until known" unit="m/s"/>
    <Float64 name="plantModel.m_f" valueReference="200" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Mass of forearm (Table 1)" unit="kg" min="0.0" max="50.0" start="0.84"/>
    <Float64 name="plantModel.l_f1" valueReference="201" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Length of forearm from the olecranon joint to the forearm centre of gravity (Table 1)" unit="m" min="0.0" max="2.0" start="0.203"/>
    <Float64 name="plantModel.l_f2" valueReference="202" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Length of forearm from the centre of gravity to the thumb web (Table 1)" unit="m" min="0.0" max="2.0" start="0.203"/>
    <Float64 name="plantModel.l_u1" valueReference="203" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Length of upper arm from the shoulder joint to its centre of gravity (Table 1; not used by eq 3)" unit="m" min="0.0" max="2.0" start="0.154"/>
    <Float64 name="plantModel.l_u2" valueReference="204" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Length of upper arm from its centre of gravity to the olecranon (Table 1; not used by eq 3)" unit="m" min="0.0" max="2.0" start="0.154"/>
    <Float64 name="plantModel.I_f" valueReference="205" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Inertia of forearm (Table 1)" unit="kg.m2" min="0.0" max="10.0" start="0.12"/>
    <Float64 name="plantModel.I_e" valueReference="206" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Moment of forearm (Table 1)" unit="kg.m2" min="0.0" max="10.0" start="0.15"/>
    <Float64 name="plantModel.gamma" valueReference="207" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Constrained forearm elevation angle (Table 1)" unit="rad" min="-6.283185307179586" max="6.283185307179586" start="1.0472"/>
    <Float64 name="plantModel.elbowAngle" valueReference="208" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Elbow angle at which eq 3's c_f is evaluated" unit="rad" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
    <Float64 name="plantModel.K_M2" valueReference="209" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Robot end-effector virtual mass gain; the default makes b_a3 + K_M2 = 0.5571 (eq 4)" unit="kg.m2" min="-10.0" max="10.0" start="0.20248500552452275"/>
    <Float64 name="plantModel.K_B2" valueReference="210" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Robot end-effector virtual damping gain; the default 5.78 is eq 4's" unit="N.m.s" min="0.0" max="1000.0" start="5.78"/>
    <Float64 name="plantModel.wn" valueReference="211" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Muscle natural frequency; the default sqrt(7.129) is eq 5.8's" unit="rad/s" min="0.0" max="1000.0" start="2.6700187265260893"/>
    <Float64 name="plantModel.zeta" valueReference="212" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Muscle damping ratio; the default 1 gives eq 5.8's 5.34 = 2 zeta wn" min="0.0" max="100.0" start="1.0"/>
    <Float64 name="plantModel.a1" valueReference="230" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Recruitment curve asymptote a1 of eq 5.2, the largest isometric torque (illustrative: the paper gives no value; 2 N.m)" unit="N.m" min="0.0" max="1000.0" start="2.0"/>
    <Float64 name="plantModel.a2" valueReference="231" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Recruitment curve rate a2 of eq 5.2 per unit normalised pulse width (illustrative: chosen so that a1 a2 / (1 + a3) F_ma(0) = 1, eq 5.8's static gain at rest)" min="0.0" max="700.0" start="2.5008192517672923"/>
    <Float64 name="plantModel.a3" valueReference="232" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Recruitment curve shape a3 of eq 5.2 (&gt; -1; &gt; 1 is a sigmoid with its inflection at ln(a3) / a2; illustrative: 4)" min="-1.0" max="1000000.0" start="4.0"/>
    <Float64 name="plantModel.forceVelocityGain" valueReference="233" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Eq 5.4's 0.54 (F_ma = gain atan(slope v + shift) + offset; the paper, from its ref 24)" min="-100.0" max="100.0" start="0.54"/>
    <Float64 name="plantModel.forceVelocitySlope" valueReference="234" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Eq 5.4's 5.69" min="-1000.0" max="1000.0" start="5.69"/>
    <Float64 name="plantModel.forceVelocityShift" valueReference="235" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Eq 5.4's 0.51" min="-100.0" max="100.0" start="0.51"/>
    <Float64 name="plantModel.forceVelocityOffset" valueReference="236" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Eq 5.4's 0.745" min="-100.0" max="100.0" start="0.745"/>
    <Float64 name="plantModel.maxVelocity" valueReference="237" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Arm velocity along the task line at which the muscle shortens at its maximum velocity; eq 5.4's v = -velocity / maxVelocity (illustrative: 1 m/s)" unit="m/s" min="0.0" max="1000.0" start="1.0"/>
    <Float64 name="plantModel.epsilon" valueReference="238" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Shape factor epsilon of the force-length relation, eq 5.5 (sqrt(0.45): Thelen 2003's exp(-(l - 1)^2 / 0.45))" min="0.0" max="100.0" start="0.6708203932499369"/>
    <Float64 name="plantModel.restLength" valueReference="239" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Muscle length at the start of the task line; eq 5.5's l = (restLength - position) / maxLength (illustrative: 0.44 m)" unit="m" min="-100.0" max="100.0" start="0.44"/>
    <Float64 name="plantModel.maxLength" valueReference="240" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): Muscle length at which eq 5.5 peaks, which normalises the length (illustrative: 0.3 m)" unit="m" min="0.0" max="100.0" start="0.3"/>
    <Float64 name="plantModel.passiveTorque" valueReference="241" causality="parameter" variability="fixed" initial="exact" description="The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): The torque F_mp = 1 stands for in eq 5 (the paper adds F_mp unscaled; 0: no passive torque, a relaxed muscle holds the arm still)" unit="N.m" min="-1000.0" max="1000.0" start="0.0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="10" dependencies="0 1" dependenciesKind="dependent dependent"/>
    <Output valueReference="11" dependencies="0" dependenciesKind="dependent"/>
    <Output valueReference="12" dependencies="" dependenciesKind=""/>
    <Output valueReference="13" dependencies="" dependenciesKind=""/>
    <Output valueReference="14" dependencies="" dependenciesKind=""/>
    <Output valueReference="15" dependencies="" dependenciesKind=""/>
    <Output valueReference="16" dependencies="" dependenciesKind=""/>
    <Output valueReference="17" dependencies="" dependenciesKind=""/>
    <Output valueReference="18" dependencies="" dependenciesKind=""/>
    <Output valueReference="19" dependencies="" dependenciesKind=""/>
    <Output valueReference="20" dependencies="" dependenciesKind=""/>
    <Output valueReference="21" dependencies="" dependenciesKind=""/>
    <Output valueReference="22" dependencies="0" dependenciesKind="dependent"/>
    <Output valueReference="23" dependencies="0" dependenciesKind="dependent"/>
    <Output valueReference="24" dependencies="0" dependenciesKind="dependent"/>
    <Output valueReference="40" dependencies="" dependenciesKind=""/>
    <Output valueReference="41" dependencies="" dependenciesKind=""/>
    <Output valueReference="45" dependencies="" dependenciesKind=""/>
    <Output valueReference="49" dependencies="" dependenciesKind=""/>
    <Output valueReference="42" dependencies="" dependenciesKind=""/>
    <Output valueReference="46" dependencies="" dependenciesKind=""/>
    <Output valueReference="50" dependencies="" dependenciesKind=""/>
    <Output valueReference="43" dependencies="" dependenciesKind=""/>
    <Output valueReference="47" dependencies="" dependenciesKind=""/>
    <Output valueReference="51" dependencies="" dependenciesKind=""/>
    <Output valueReference="44" dependencies="" dependenciesKind=""/>
    <Output valueReference="48" dependencies="" dependenciesKind=""/>
    <Output valueReference="52" dependencies="" dependenciesKind=""/>
    <Output valueReference="26" dependencies="" dependenciesKind=""/>
    <Output valueReference="25" dependencies="" dependenciesKind=""/>
    <Output valueReference="31" dependencies="" dependenciesKind=""/>
    <Output valueReference="32" dependencies="" dependenciesKind=""/>
    <Output valueReference="138" dependencies="" dependenciesKind=""/>
    <Output valueReference="139" dependencies="" dependenciesKind=""/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="15"/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="17"/>
    <InitialUnknown valueReference="18"/>
    <InitialUnknown valueReference="19"/>
    <InitialUnknown valueReference="20"/>
    <InitialUnknown valueReference="21"/>
    <InitialUnknown valueReference="22"/>
    <InitialUnknown valueReference="23"/>
    <InitialUnknown valueReference="24"/>
    <InitialUnknown valueReference="40"/>
    <InitialUnknown valueReference="41"/>
    <InitialUnknown valueReference="45"/>
    <InitialUnknown valueReference="49"/>
    <InitialUnknown valueReference="42"/>
    <InitialUnknown valueReference="46"/>
    <InitialUnknown valueReference="50"/>
    <InitialUnknown valueReference="43"/>
    <InitialUnknown valueReference="47"/>
    <InitialUnknown valueReference="51"/>
    <InitialUnknown valueReference="44"/>
    <InitialUnknown valueReference="48"/>
    <InitialUnknown valueReference="52"/>
    <InitialUnknown valueReference="26"/>
    <InitialUnknown valueReference="25"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="138"/>
    <InitialUnknown valueReference="139"/>
  </ModelStructure>
</fmiModelDescription>
