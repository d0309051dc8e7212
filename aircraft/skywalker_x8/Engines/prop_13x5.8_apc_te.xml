<?xml version="1.0"?>
<!--
  Fixed-pitch 2-blade pusher propeller, 13 in diameter, pitch/diameter 0.444 (13 x 5.8 in),
  APC Thin-Electric family.

  Where the numbers come from:
  - C_THRUST(J), C_POWER(J): APC's PER3 performance data of the APC 18x8E (pitch/diameter
    0.444) at 10000 rpm, the table JSBSim 1.3.3 ships as engine/APC_18x8E.xml. Thrust and
    power coefficients of geometrically similar propellers depend on J and pitch/diameter only
    (Reynolds effects aside), so the 18x8E coefficients describe a 13 in propeller of the same
    family and the same pitch/diameter. Resampled every 0.0405 in J.
    The last rows (J 0.63 and 0.70) extend the data linearly along its last slope so that a
    windmilling propeller (low throttle at high airspeed) still feels drag; the PER3 data stop
    at zero thrust.
  - 13 in diameter: inside the 11-14 in range used on the Skywalker X8 (X8 build logs); with
    the AXi 2826/12 on 4S it gives the X8 a top level speed near 27 m/s at a static current
    near the motor's 38 A rating.
  - ixx: (1/12) m D^2 with m = 72.9 g (18x8E) scaled by (13/18)^3 for a similar blade: 27.5 g.
    The rotor inertia sets the spin-up time constant (about 0.1 s with this motor).
  The PER3 rpm-dependent Reynolds corrections are left out: they were tabulated for the 18 in
  blade and do not transfer to a 13 in one.
-->
<propeller name="13x5.8 APC Thin-Electric family">
  <ixx unit="KG*M2"> 2.50e-04 </ixx>
  <diameter unit="IN"> 13 </diameter>
  <numblades> 2 </numblades>
  <constspeed> 0 </constspeed>

  <table name="C_THRUST" type="internal">
    <tableData>
      0.0000   0.0836
      0.0405   0.0806
      0.0809   0.0771
      0.1214   0.0732
      0.1619   0.0688
      0.2023   0.0640
      0.2428   0.0586
      0.2833   0.0527
      0.3237   0.0464
      0.3642   0.0397
      0.4047   0.0327
      0.4451   0.0254
      0.4856   0.0181
      0.5260   0.0107
      0.5665   0.0035
      0.5867  -0.0001
      0.6300  -0.0078
      0.7000  -0.0203
    </tableData>
  </table>

  <table name="C_POWER" type="internal">
    <tableData>
      0.0000   0.0250
      0.0405   0.0255
      0.0809   0.0258
      0.1214   0.0259
      0.1619   0.0258
      0.2023   0.0254
      0.2428   0.0247
      0.2833   0.0236
      0.3237   0.0222
      0.3642   0.0203
      0.4047   0.0181
      0.4451   0.0155
      0.4856   0.0126
      0.5260   0.0093
      0.5665   0.0058
      0.5867   0.0040
      0.6300   0.0001
      0.7000  -0.0061
    </tableData>
  </table>
</propeller>
