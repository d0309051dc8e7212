<?xml version="1.0"?>
<!--
  Skywalker X8: a 2.1 m electric flying wing, the carrier of nonstop-mav.

  Sources (every number below names its own in a comment):
  [G18] K. Gryte, R. Hann, M. Alam, J. Rohac, T. A. Johansen, T. I. Fossen, "Aerodynamic
        modeling of the Skywalker X8 fixed-wing unmanned aerial vehicle", ICUAS 2018; the model
        as published by its first author in github.com/krisgry/x8 (x8_param.mat), including its
        flight-test adjustments of C_m0, C_m_alpha, C_m_delta_e and C_n_r (x6, winglets).
  [FCAT] The clean-wing (icing = 0) Skywalker X8 lift table from -4 to 18 deg in NTNU's fcat
        toolbox (github.com/rukleiven/fcat, skywalkerX8_data/long_coeff_data.py): the published
        X8 lift data that reach stall ([G18]'s fit is linear). Below 8 deg it lies within 0.06
        of [G18]'s C_L0 + C_L_alpha alpha.
  [FP]  Flat-plate normal force C_N = 2 sin(alpha) (Hoerner, Fluid-Dynamic Drag), i.e.
        C_L = 2 sin cos, C_D = 2 sin^2: used only past stall, beyond 20 to 30 deg.
  [INR] Inertia of the X8 as NTNU's fcat toolbox gives it (SkywalkerX8Constants); [G18]'s own
        inertia came from "very rough initial tests" (krisgry/x8 README).

  Frames: the structural origin is the centre of gravity (x aft, y right, z up), so AERORP =
  CG = VRP and the published coefficients, which refer to the CG, apply unchanged. The pusher
  propeller's thrust line passes through the CG, as in [G18]'s model (thrust along body x).
  The tow hook 5 cm below the CG takes the cable force in local NED axes (external_reactions).
  No landing gear: a belly skid and wing-tip contacts (ground_reactions).

  JSBSim's own trim (FGFDMExec::DoTrim), measured with JSBSim 1.3.3:
  - do_trim(2), on the ground: converges (theta 0.29 deg, resting on the three belly skids), and
    the aircraft then stays put (it moves less than a micrometre in 10 s).
  - do_trim(0), longitudinal: its alpha and pitch-trim axes work (the FCS adds
    fcs/pitch-trim-cmd-norm to the elevator), but its throttle axis sets each throttle through
    FGPropulsion::GetSteadyState, which time-marches the motor and propeller with a fixed 0.5 s
    explicit Euler step. That is stable only for a rotor time constant above 0.25 s; this
    propeller's, with its physical inertia (Engines/prop_13x5.8_apc_te.xml), is 0.05 s. The march
    diverges (it ends at 0 rpm), and do_trim(0) fails with "udot doesn't appear to be trimmable".
    Measured: the march reaches the steady rpm only for ixx >= 8.4e-4 (14 m/s) to 9.6e-4 kg m^2
    (24 m/s), 4 to 5 times the physical 2.0e-4. The steady state itself does not depend on ixx:
    with ixx 1.2e-3 in a copy of the model, do_trim(0) converges at 14, 18 and 24 m/s (500 m):
    alpha 5.04 / 2.68 / 1.12 deg, throttle 0.550 / 0.671 / 0.883, pitch trim -0.180 / +0.011 /
    +0.137 (elevons -4.5 / +0.3 / +3.4 deg), residual |udot|, |wdot| below 2e-4 m/s^2; and that
    trim, applied to this model with its propeller spun up by stepping at the model's own rate
    while the airframe is held at the initial condition (repeat: fdm.set_trim_status(True);
    fdm.run_ic(); fdm.set_trim_status(False); fdm.run()), holds it: 2 s later the airspeed is
    within 0.005 m/s and the height within 1.1 cm (the roll that do_trim(0) leaves to the
    propeller torque has grown to 1.6 to 2.2 deg; tests/test_x8_stock_jsbsim.py). A plain JSBSim user trims that way or with the
    heavier copy; the values agree with nonstop_mav's own trim (alpha 2.68 deg, throttle 0.671,
    elevator +0.011 at 18 m/s).
  - do_trim(1), full: cannot converge for this aircraft, whatever the propeller. Its axes add
    vdot/phi, pdot/aileron and rdot/rudder. The X8 has no rudder (fcs/rudder-cmd-norm moves
    nothing: d rdot / d rudder = 0), and the aileron that cancels the propeller's reaction torque
    (-0.10 to -0.21 N m at 14 to 24 m/s) yaws the aircraft (C_n_delta_a and the product of
    inertia): with pdot nulled, rdot stays -0.007 to -0.014 rad/s^2, 70 to 140 times FGTrim's
    tolerance of 1e-4, and FGTrim stops with "rdot doesn't appear to be trimmable". A tailless
    aircraft without rudder balances that yaw with a small sideslip (0.03 deg, with bank -0.02 to
    -0.04 deg, trims all six accelerations), and no stock FGTrim mode has a sideslip axis for
    the yaw acceleration (its modes tie rdot to the rudder).
-->
<fdm_config name="skywalker_x8" version="2.0" release="BETA">
  <fileheader>
    <author>nonstop-mav</author>
    <description>Skywalker X8 electric flying wing, cable carrier</description>
    <version>1.0</version>
    <reference refID="G18" author="Gryte et al." title="Aerodynamic modeling of the Skywalker X8 fixed-wing unmanned aerial vehicle" date="2018"/>
  </fileheader>

  <metrics>
    <!-- [G18]: S = 0.75 m^2, b = 2.1 m, mean chord 0.3571 m (S / b). -->
    <wingarea unit="M2"> 0.75 </wingarea>
    <wingspan unit="M"> 2.1 </wingspan>
    <chord unit="M"> 0.3571 </chord>
    <htailarea unit="M2"> 0 </htailarea>
    <htailarm unit="M"> 0 </htailarm>
    <vtailarea unit="M2"> 0 </vtailarea>
    <vtailarm unit="M"> 0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="VRP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <!-- [INR]: products of inertia with JSBSim's sign convention (the tensor holds -ixz);
         fcat's tensor entry is -0.031 kg m^2. -->
    <ixx unit="KG*M2"> 0.340 </ixx>
    <iyy unit="KG*M2"> 0.165 </iyy>
    <izz unit="KG*M2"> 0.400 </izz>
    <ixz unit="KG*M2"> 0.031 </ixz>
    <!-- [G18]: take-off mass 3.364 kg (airframe, motor, battery, avionics). -->
    <emptywt unit="KG"> 3.364 </emptywt>
    <location name="CG" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- A belly-landing flying wing: it rests on the flat underside of its centre body and, rolled
         by more than about 4 deg, on a wing tip. Locations (structural frame, m; estimates from the
         published planform, span 2.1 m [G18], not measured): a belly skid under the nose, 0.35 m
         ahead of the CG, and two at the rear of the centre body, 0.15 m aft and 0.10 m to either
         side (ahead of the pusher propeller at 0.40 m), all 0.08 m below the CG; the wing tips,
         1.05 m out and 0.30 m aft, at the CG's height. The skids carry the weight (W = 3.364 kg
         x 9.81 = 33.0 N): nose 30 %, each rear skid 35 %.
         Springs and dampers, sized from the weight and for JSBSim's fixed-step explicit
         integration (rotational rates by rectangular Euler, translational by Adams-Bashforth 2):
         a contact mode is resolved while omega dt and (c/m or c r^2/I) dt stay below about 0.5,
         here for steps of 1/120 s and, with margin to spare, 1/60 s:
         - skids: k = W / 0.05 m = 660 N/m (as loaded they give 1.5 to 1.75 cm: foam belly on
           grass); heave on the three skids omega = sqrt(3 k / m) = 24 rad/s, pitch 26 rad/s;
           c = 27 N s/m each, damping ratio 0.5 of the heave mode (c_total = 0.5 x 2 sqrt(3 k m)):
           c_total dt / m = 0.20 and pitch c sum(x^2) dt / Iyy = 0.23 at 120 Hz.
         - wing tips: on one tip the roll mode has the 1.05 m lever arm and Ixx = 0.34 kg m^2:
           k = 400 N/m (omega = 36 rad/s), c = 8 N s/m (damping ratio 0.36; c r^2 dt / Ixx =
           0.22 at 120 Hz). The previous 90 N s/m gave c r^2 dt / Ixx = 2.4, beyond the
           explicit-Euler limit of 2: once both tips touched the roll rate diverged, and the
           aircraft tumbled over within 6 s of a converged ground trim.
         Friction: static 0.8, dynamic 0.5, a foam and plastic skid on grass or asphalt (assumed:
         dry plastics on rough ground are typically 0.4 to 0.8; no X8 measurement). JSBSim holds
         a contact that moves slower than 1e-3 ft/s with static friction; measured at the tow
         hook after a ground trim, a sideways pull of 26 N (0.8 W) and a pull along the body of
         17 N (0.5 W: the contacts slip into dynamic friction first) are held. -->
    <contact type="STRUCTURE" name="BELLY_NOSE">
      <location unit="M"> <x> -0.35 </x> <y> 0 </y> <z> -0.08 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 660 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 27 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="BELLY_REAR_LEFT">
      <location unit="M"> <x> 0.15 </x> <y> -0.1 </y> <z> -0.08 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 660 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 27 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="BELLY_REAR_RIGHT">
      <location unit="M"> <x> 0.15 </x> <y> 0.1 </y> <z> -0.08 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 660 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 27 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_TIP">
      <location unit="M"> <x> 0.3 </x> <y> -1.05 </y> <z> 0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 400 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 8 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_TIP">
      <location unit="M"> <x> 0.3 </x> <y> 1.05 </y> <z> 0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 400 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 8 </damping_coeff>
    </contact>
  </ground_reactions>

  <external_reactions>
    <!-- The cable end. The simulator writes the force on the carrier each step:
         external_reactions/hook/x, /y, /z (a unit vector, NED) and /magnitude (lbf). -->
    <force name="hook" frame="LOCAL">
      <location unit="M"> <x> 0 </x> <y> 0 </y> <z> -0.05 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </force>
  </external_reactions>

  <propulsion>
    <engine file="axi_2826_12">
      <thruster file="prop_13x5.8_apc_te">
        <!-- Pusher behind the wing on the centreline, thrust line through the CG. -->
        <location unit="M"> <x> 0.40 </x> <y> 0 </y> <z> 0 </z> </location>
        <orient unit="DEG"> <pitch> 0 </pitch> <roll> 0 </roll> <yaw> 0 </yaw> </orient>
        <sense> 1 </sense>
        <p_factor> 0 </p_factor>
      </thruster>
    </engine>
  </propulsion>

  <system file="x8_fcs"/>

  <aerodynamics>
    <!-- Coefficients as in [G18]: alpha, beta in rad, rates made non-dimensional with
         b/(2V) (roll, yaw) and c/(2V) (pitch); virtual elevator and aileron from x8_fcs. -->

    <axis name="LIFT">
      <function name="aero/force/lift_alpha">
        <description>C_L(alpha): [FCAT] from -4 to 18 deg (C_L,max 0.987 at 17 deg), extended
          below -4 deg along its slope to -10 deg, [FP] beyond stall</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -1.5708  0.0000
              -0.7854 -1.0000
              -0.5236 -0.8660
              -0.3491 -0.6428
              -0.1745 -0.6980
              -0.0698 -0.2635
              -0.0349 -0.1186
               0.0000  0.0301
               0.0349  0.1798
               0.0698  0.3281
               0.1047  0.4723
               0.1396  0.6093
               0.1745  0.7343
               0.1920  0.7903
               0.2094  0.8275
               0.2269  0.8735
               0.2443  0.9151
               0.2618  0.9508
               0.2793  0.9767
               0.2967  0.9867
               0.3142  0.9817
               0.5236  0.8660
               0.7854  1.0000
               1.5708  0.0000
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift_q">
        <description>C_L_q = 3.87 [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/ci2vel</property>
          <property>velocities/q-aero-rad_sec</property>
          <value>3.87</value>
        </product>
      </function>
      <function name="aero/force/lift_elevator">
        <description>C_L_delta_e = 0.2781 per rad [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>fcs/x8/elevator-rad</property>
          <value>0.2781</value>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag_alpha">
        <description>C_D(alpha) = 0.0197 + 0.0791 alpha + 1.0555 alpha^2 [G18] from -10 to 20 deg,
          [FP] 2 sin^2(alpha) from 30 deg on</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -1.5708  2.0000
              -1.0472  1.5000
              -0.7854  1.0000
              -0.5236  0.5000
              -0.1745  0.0380
              -0.1396  0.0292
              -0.1047  0.0230
              -0.0698  0.0193
              -0.0349  0.0182
               0.0000  0.0197
               0.0349  0.0237
               0.0698  0.0304
               0.1047  0.0396
               0.1396  0.0513
               0.1745  0.0657
               0.2094  0.0826
               0.2443  0.1020
               0.2793  0.1241
               0.3142  0.1487
               0.3491  0.1759
               0.5236  0.5000
               0.7854  1.0000
               1.0472  1.5000
               1.5708  2.0000
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/drag_beta">
        <description>C_D(beta) = -0.005843 beta + 0.1478 beta^2 [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product> <value>-0.005843</value> <property>aero/beta-rad</property> </product>
            <product> <value>0.1478</value> <property>aero/beta-rad</property> <property>aero/beta-rad</property> </product>
          </sum>
        </product>
      </function>
      <function name="aero/force/drag_elevator">
        <description>C_D_delta_e = 0.06335 per rad^2, quadratic in the deflection [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>fcs/x8/elevator-rad</property>
          <property>fcs/x8/elevator-rad</property>
          <value>0.06335</value>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side">
        <description>C_Y = -0.2239 beta - 0.1374 p' + 0.0839 r' + 0.0433 delta_a [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product> <value>-0.2239</value> <property>aero/beta-rad</property> </product>
            <product> <value>-0.1374</value> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <value>0.0839</value> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product> <value>0.0433</value> <property>fcs/x8/aileron-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll">
        <description>C_l = -0.0849 beta - 0.4042 p' + 0.0555 r' + 0.1202 delta_a [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <value>-0.0849</value> <property>aero/beta-rad</property> </product>
            <product> <value>-0.4042</value> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <value>0.0555</value> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product> <value>0.1202</value> <property>fcs/x8/aileron-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch_alpha">
        <description>C_m(alpha) = 0.02275 - 0.4629 alpha [G18, flight-adjusted], held constant
          beyond +-30 deg</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -0.5236  0.2651
               0.5236 -0.2196
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/moment/pitch_rate">
        <description>C_m_q = -1.3012 [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>aero/ci2vel</property>
          <property>velocities/q-aero-rad_sec</property>
          <value>-1.3012</value>
        </product>
      </function>
      <function name="aero/moment/pitch_elevator">
        <description>C_m_delta_e = -0.2292 per rad [G18, flight-adjusted]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>fcs/x8/elevator-rad</property>
          <value>-0.2292</value>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw">
        <description>C_n = 0.0283 beta + 0.004366 p' - 0.072 r' - 0.00339 delta_a [G18]</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <value>0.0283</value> <property>aero/beta-rad</property> </product>
            <product> <value>0.004366</value> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <value>-0.072</value> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product> <value>-0.00339</value> <property>fcs/x8/aileron-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
