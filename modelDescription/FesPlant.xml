<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FesPlant" guid="{0825d541-1782-c432-5919-165fde3362b9}" description="Linearised Hill-type muscle (eq 5.8) in series with the arm-robot interaction model (eqs 2-4) of the FES + PULSR rehabilitation scheme" generationTool="fes-ilc fmi-boundary 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="FesPlant" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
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
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Trial boundaries, learning updates and other model events"/>
    <Category name="logStatusWarning" description="Warnings (always logged)"/>
    <Category name="logStatusError" description="Errors (always logged)"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.05"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="stimulation" valueReference="0" causality="input" variability="continuous" description="W_PD: stimulation from the controller (pulse-width duty, dimensionless), held over each step">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="reset" valueReference="0" causality="input" variability="discrete" description="While true over a step, the arm is returned to rest at the start of the task line by the end of that step (the reset of the reset-test-run trials)">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="position" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Displacement along the task line (the plant output of eqs 2 and 4)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="velocity" valueReference="2" causality="output" variability="continuous" initial="calculated" description="Velocity along the task line">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="torque" valueReference="3" causality="output" variability="continuous" initial="calculated" description="T_beta: muscle activation produced by the stimulation (eq 5.7)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="m_f" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="Mass of forearm (Table 1)">
      <Real unit="kg" min="0.0" max="50.0" start="0.84"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="l_f1" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="Length of forearm from the olecranon joint to the forearm centre of gravity (Table 1)">
      <Real unit="m" min="0.0" max="2.0" start="0.203"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="l_f2" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="Length of forearm from the centre of gravity to the thumb web (Table 1)">
      <Real unit="m" min="0.0" max="2.0" start="0.203"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="l_u1" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="Length of upper arm from the shoulder joint to its centre of gravity (Table 1; not used by eq 3)">
      <Real unit="m" min="0.0" max="2.0" start="0.154"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="l_u2" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="Length of upper arm from its centre of gravity to the olecranon (Table 1; not used by eq 3)">
      <Real unit="m" min="0.0" max="2.0" start="0.154"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="I_f" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="Inertia of forearm (Table 1)">
      <Real unit="kg.m2" min="0.0" max="10.0" start="0.12"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="I_e" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="Moment of forearm (Table 1)">
      <Real unit="kg.m2" min="0.0" max="10.0" start="0.15"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="gamma" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="Constrained forearm elevation angle (Table 1)">
      <Real unit="rad" min="-6.283185307179586" max="6.283185307179586" start="1.0472"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="elbowAngle" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="Elbow angle at which eq 3's c_f is evaluated">
      <Real unit="rad" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="K_M2" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="Robot end-effector virtual mass gain; the default makes b_a3 + K_M2 = 0.5571 (eq 4)">
      <Real unit="kg.m2" min="-10.0" max="10.0" start="0.20248500552452275"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="K_B2" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="Robot end-effector virtual damping gain; the default 5.78 is eq 4's">
      <Real unit="N.m.s" min="0.0" max="1000.0" start="5.78"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="wn" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="Muscle natural frequency; the default sqrt(7.129) is eq 5.8's">
      <Real unit="rad/s" min="0.0" max="1000.0" start="2.6700187265260893"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="zeta" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="Muscle damping ratio; the default 1 gives eq 5.8's 5.34 = 2 zeta wn">
      <Real min="0.0" max="100.0" start="1.0"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="b_a3" valueReference="30" causality="calculatedParameter" variability="fixed" initial="calculated" description="Eq 3: m_f l_f1^2 + I_f + I_e (sin gamma / (1 - cos^2 elbowAngle cos^2 gamma))^2">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="inertia" valueReference="31" causality="calculatedParameter" variability="fixed" initial="calculated" description="Total inertia b_a3 + K_M2, the s^2 coefficient of eq 2 (0.5571 in eq 4)">
      <Real unit="kg.m2"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="" dependenciesKind=""/>
      <Unknown index="4" dependencies="" dependenciesKind=""/>
      <Unknown index="5" dependencies="" dependenciesKind=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
