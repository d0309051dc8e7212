<?xml version="1.0"?>
<!--
  Flight control system of the Skywalker X8: two elevons and a throttle.

  Inputs are JSBSim's normalised pilot commands (fcs/aileron-cmd-norm > 0 rolls right,
  fcs/elevator-cmd-norm > 0 is trailing edge down, i.e. nose down; fcs/throttle-cmd-norm in
  [0, 1]) and trims: fcs/pitch-trim-cmd-norm adds to the elevator command and
  fcs/roll-trim-cmd-norm to the aileron command (JSBSim's own trim sets the pitch trim). The X8
  has no rudder: fcs/rudder-cmd-norm (and yaw trim) is accepted and goes nowhere, which is why
  JSBSim's full trim, do_trim(1), cannot converge on it (skywalker_x8.xml).

  Limits and rates:
  - elevon travel +-25 deg (0.4363 rad). This is a rigging choice, not a published X8 figure:
    it is enough to trim from the lowest level-flight speed (about 20 deg trailing edge up) to
    the top speed (about 6 deg down) and still leave roll authority.
  - elevon rate 7.48 rad/s (429 deg/s): Hitec HS-225MG, the servo of an X8 build log,
    0.14 s per 60 deg at 4.8 V.
  - throttle clipped to [0, 1]; how fast thrust follows it is set by the motor and propeller
    inertia in the propulsion model (time constant about 0.1 s).
  The mixer gives each elevon elevator +- aileron and clips the sum, so a saturated elevon keeps
  the larger of the two demands as a real servo mixer does.

  Outputs used by the aerodynamics (the "virtual" surfaces of Gryte et al. 2018):
  fcs/x8/elevator-rad = (left + right) / 2 and fcs/x8/aileron-rad = (left - right) / 2,
  positive aileron rolls right.
-->
<system name="x8_fcs">
  <channel name="elevons">
    <!-- Pilot command plus trim, as JSBSim's own trim (FGTrim: pitch trim in do_trim(0) and (1))
         and FlightGear write them; not clipped here, so with zero trim the mixer sees exactly the
         pilot commands. -->
    <summer name="fcs/x8/pitch-cmd-norm">
      <input>fcs/elevator-cmd-norm</input>
      <input>fcs/pitch-trim-cmd-norm</input>
    </summer>
    <summer name="fcs/x8/roll-cmd-norm">
      <input>fcs/aileron-cmd-norm</input>
      <input>fcs/roll-trim-cmd-norm</input>
    </summer>
    <summer name="fcs/x8/left-elevon-cmd-norm">
      <input>fcs/x8/pitch-cmd-norm</input>
      <input>fcs/x8/roll-cmd-norm</input>
      <clipto><min>-1</min><max>1</max></clipto>
    </summer>
    <summer name="fcs/x8/right-elevon-cmd-norm">
      <input>fcs/x8/pitch-cmd-norm</input>
      <input>-fcs/x8/roll-cmd-norm</input>
      <clipto><min>-1</min><max>1</max></clipto>
    </summer>
    <pure_gain name="fcs/x8/left-elevon-cmd-rad">
      <input>fcs/x8/left-elevon-cmd-norm</input>
      <gain>0.4363</gain>
    </pure_gain>
    <pure_gain name="fcs/x8/right-elevon-cmd-rad">
      <input>fcs/x8/right-elevon-cmd-norm</input>
      <gain>0.4363</gain>
    </pure_gain>
    <actuator name="fcs/x8/left-elevon-pos-rad">
      <input>fcs/x8/left-elevon-cmd-rad</input>
      <rate_limit>7.48</rate_limit>
      <clipto><min>-0.4363</min><max>0.4363</max></clipto>
    </actuator>
    <actuator name="fcs/x8/right-elevon-pos-rad">
      <input>fcs/x8/right-elevon-cmd-rad</input>
      <rate_limit>7.48</rate_limit>
      <clipto><min>-0.4363</min><max>0.4363</max></clipto>
    </actuator>
    <fcs_function name="fcs/x8/elevator-rad">
      <function>
        <product>
          <value>0.5</value>
          <sum>
            <property>fcs/x8/left-elevon-pos-rad</property>
            <property>fcs/x8/right-elevon-pos-rad</property>
          </sum>
        </product>
      </function>
    </fcs_function>
    <fcs_function name="fcs/x8/aileron-rad">
      <function>
        <product>
          <value>0.5</value>
          <difference>
            <property>fcs/x8/left-elevon-pos-rad</property>
            <property>fcs/x8/right-elevon-pos-rad</property>
          </difference>
        </product>
      </function>
    </fcs_function>
  </channel>
  <channel name="throttle">
    <pure_gain name="fcs/x8/throttle-norm">
      <input>fcs/throttle-cmd-norm</input>
      <gain>1</gain>
      <clipto><min>0</min><max>1</max></clipto>
      <output>fcs/throttle-pos-norm</output>
    </pure_gain>
  </channel>
</system>
