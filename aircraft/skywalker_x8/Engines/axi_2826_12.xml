<?xml version="1.0"?>
<!--
  Brushless DC motor of the Skywalker X8 carrier: Model Motors AXi 2826/12 Gold Line V2 on a
  4-cell LiPo.

  Source of every number (JSBSim's FGBrushLessDCMotor takes the three "motor constants" of
  Drela's first-order DC-motor model, I = (V - rpm/Kv)/R, Q = (I - I0)/Kv):
  - velocityconstant 740 rpm/V, coilresistance 0.055 ohm, noloadcurrent 1.4 A: the catalogue
    figures of the AXi 2826/12 Gold Line V2 as tabulated in the Model Motors data used by
    motor-sizing tools (Kv 740, Ri 55 mOhm, I0 1.4 A, 38 A maximum continuous current).
  - maxvolts 14.8 V: 4S LiPo nominal voltage (4 x 3.7 V). Skywalker X8 builders commonly fly
    "4S ~800 KV motors with 11-14 inch propellers" (X8 build logs); the AXi 2826/12 is such a
    motor.
  Not modelled: battery sag and ESC losses (the motor sees maxvolts x throttle), the 38 A
  current limit (the model reports propulsion/engine/current-amperes; the autopilot's throttle
  limit keeps it near 38 A).
-->
<brushless_dc_motor name="AXi 2826/12 Gold Line V2, 4S">
  <maxvolts unit="VOLTS"> 14.8 </maxvolts>
  <velocityconstant> 740 </velocityconstant>
  <coilresistance unit="OHMS"> 0.055 </coilresistance>
  <noloadcurrent unit="AMPERES"> 1.4 </noloadcurrent>
</brushless_dc_motor>
