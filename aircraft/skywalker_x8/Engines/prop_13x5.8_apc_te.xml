<?xml version="1.0"?>
<!--
  Fixed-pitch 2-blade pusher propeller, 13 in diameter, pitch/diameter 0.446 (13 x 5.8 in),
  APC Thin-Electric family.

  C_THRUST(J), C_POWER(J), over every advance ratio the X8 meets (derive_propeller.py prints the
  tables, the calibration and the checks below; python aircraft/skywalker_x8/derive_propeller.py):
  - J <= 0.587: APC's PER3 performance data of the APC 18x8E (pitch/diameter 0.444) at 10000 rpm,
    the rows JSBSim 1.3.3 ships as engine/APC_18x8E.xml [PER3]. Thrust and power coefficients of
    geometrically similar propellers depend on J and pitch/diameter only (Reynolds and Mach
    effects aside), so they describe a 13 in propeller of the same family and pitch/diameter.
    PER3 data are APC's own computed performance, and they stop at zero thrust. Resampled every
    0.0405 in J.
  - J > 0.587: blade-element momentum theory of the same propeller, calibrated on those PER3 rows:
    constant-pitch helix (P/D 0.444, the 18x8E's: the 13 x 5.8's 0.446 is taken as equal, as
    for the PER3 rows), chord distribution of APC's 10x5E geometry file [PE0]
    (c/R, hub transition at r/R 0.19, aspect ratio R/c_mean 5.15), annulus momentum with Prandtl
    tip loss [GL] and Buhl's turbulent-wake relation [BU], solved as in [NI]; section polar:
    linear lift about the zero-lift angle of the APC12 (= NACA 4412 [PE0], alpha_0 -4 deg [AvD]),
    stall at C_L,max and at C_L,min = -0.5 (assumed), parabolic profile drag; past stall on
    either side a flat plate, C_N = C_N90 sin(alpha) [HO], C_N90 = 1.11 + 0.018 x 5.15 = 1.20 for
    the blade's aspect ratio [VC] (Hoerner's finite plates: C_D 1.2 to 1.3 at aspect ratios 5 to
    10; the infinite plate's 2.0 would make the large-J drag 57 % larger).
    Fitted: alpha_0 -3.90 deg, lift slope 5.74 /rad, C_D0 0.0116, C_L,max 1.70; the theory then
    reproduces all 30 PER3 rows with an RMS error of 0.0002 in C_T and C_P. Fitted on the rows
    J <= 0.40 only, it predicts the rows 0.40 to 0.587 within 0.0005 (C_T) and 0.0006 (C_P).
    The 0.0004/0.0005 mismatch at J = 0.587 is faded out linearly by J = 1.
  - What the rows cover: steady flight at 14 to 25 m/s and any throttle reaches J 0 to 810. At
    zero throttle the motor, at 0 V, brakes the propeller (regeneratively and through its
    friction torque I0/Kv = 0.018 N m) to 3 to 130 rpm: J 810 at 14 m/s, 84 at 18, 36 at 25. JSBSim
    computes J = V / (n D) down to n = 0.01 rev/s and holds a table constant beyond its last row,
    so the rows go on to J = 12377 (V / (0.01 D) at 40 m/s). Large J is the nearly stopped
    propeller: its stalled blades make a drag ~ V^2 and a torque ~ V^2, so C_T -> -0.0317 J^2 and
    C_P -> -0.0140 J^2 (T = C_T rho n^2 D^4 = -0.0317 rho V^2 D^2: -1.31 N at 18 m/s and 500 m;
    a C_P growing like J^3 would mean a finite windmilling power, an infinite torque, at 0 rpm).
    Between J 0.6 and 1.5 (windmilling at part throttle) the assumed negative stall matters:
    C_L,min -0.3 or -0.8 moves C_T there by up to 20 %.
  - Not covered, a JSBSim limit: a propeller at rest (below 0.01 rev/s) has no thrust at all
    (JSBSim's thrust is C_T rho n^2 D^4), and at zero throttle it stays at rest. At zero throttle
    the windmilling torque of the stopped blades, 0.00224 rho V^2 D^3, overcomes the motor's
    friction only above 13.9 m/s (500 m; 13.5 m/s at sea level): below that speed the propeller
    stops and its drag (0.82 N at 14 m/s) is lost.
  The PER3 rpm-dependent Reynolds corrections are left out: they were tabulated for the 18 in
  blade and do not transfer to a 13 in one.

  ixx 2.0e-4 kg m^2, the spinning mass of propeller and motor rotor:
  - blade 1.84e-4: APC gives the 10x5E's moment of inertia as 5.5e-5 kg m^2 (20.3 g) [PE0];
    scaled to 13 in as a geometrically similar blade (I ~ D^5) that is 2.04e-4, and with the mass
    interpolated between the 10x5E's 20.3 g and the 18x8E's 72.9 g (JSBSim's APC_18x8E.xml: larger
    APC blades are relatively thinner) it is 1.64e-4; the mean of the two. (The previous value,
    2.5e-4, was the uniform-rod estimate m D^2 / 12, which APC's own 10x5E figure shows to be
    twice too large.)
  - rotor 1.7e-5: the AXi 2826/12 (35 mm diameter, 54 mm long, about 180 g) is an outrunner whose bell
    is the rotor: a steel-and-magnet tube 17.5 to 14.5 mm in radius over the 26 mm stator
    (about 60 g at 7.6 g/cm^3, 1.5e-5) and its end cap (1.2e-6): an estimate from the
    dimensions, not a published figure.
  The spin-up time constant is 0.05 s (JSBSim, small throttle steps at 16 and 24 m/s). JSBSim's
  own steady-state search (FGPropulsion::GetSteadyState, used by its trim on the throttle axis)
  marches the propeller with a fixed 0.5 s explicit Euler step, which is stable only for a time
  constant above 0.25 s: measured, it reaches the steady rpm for ixx >= 8.4e-4 (14 m/s) to
  9.6e-4 kg m^2 (24 m/s, full throttle), 4 to 5 times the physical value. See skywalker_x8.xml.

  Sources:
  [PER3] APC Propellers, PER3_18x8E.dat (JSBSim 1.3.3 engine/APC_18x8E.xml).
  [PE0]  APC Propellers, 10x5E-PERF.PE0 geometry file, v2025-1001.
  [GL]   H. Glauert, The Elements of Aerofoil and Airscrew Theory, 2nd ed., 1947.
  [BU]   M. L. Buhl, NREL/TP-500-36834, 2005.
  [NI]   S. A. Ning, Wind Energy 17 (2014) 1327-1345.
  [AvD]  I. H. Abbott, A. E. von Doenhoff, Theory of Wing Sections, 1959.
  [HO]   S. F. Hoerner, Fluid-Dynamic Drag, 1965.
  [VC]   L. A. Viterna, R. D. Corrigan, NASA CP-2230, 1982.
-->
<propeller name="13x5.8 APC Thin-Electric family">
  <ixx unit="KG*M2"> 2.0e-04 </ixx>
  <diameter unit="IN"> 13 </diameter>
  <numblades> 2 </numblades>
  <constspeed> 0 </constspeed>

  <table name="C_THRUST" type="internal">
    <tableData>
       0.0000    +0.08360
       0.0405    +0.08060
       0.0809    +0.07710
       0.1214    +0.07320
       0.1619    +0.06880
       0.2023    +0.06400
       0.2428    +0.05860
       0.2833    +0.05270
       0.3237    +0.04640
       0.3642    +0.03970
       0.4047    +0.03270
       0.4451    +0.02540
       0.4856    +0.01810
       0.5260    +0.01070
       0.5665    +0.00350
       0.5867    -0.00010
       0.6000    -0.00261
       0.6500    -0.01182
       0.7000    -0.02035
       0.7500    -0.02780
       0.8000    -0.03397
       0.8500    -0.03887
       0.9000    -0.04270
       0.9500    -0.04573
       1.0000    -0.04827
       1.0500    -0.05056
       1.1000    -0.05287
       1.1500    -0.05537
       1.2000    -0.05814
       1.4400    -0.07572
       1.7280    -0.10391
       2.0740    -0.14481
       2.4880    -0.20283
       2.9860    -0.28585
       3.5830    -0.40494
       4.3000    -0.57672
       5.1600    -0.82471
       6.1920    -1.18320
       7.4300    -1.70134
       8.9160    -2.45056
      10.6990    -3.53324
      12.8390    -5.09781
      15.4070    -7.35735
      18.4880   -10.61862
      22.1860   -15.32611
      26.6230   -22.11685
      31.9480   -31.91248
      38.3380   -46.03791
      46.0050   -66.40006
      55.2060   -95.75356
      66.2470  -138.05894
      79.4970  -199.02823
      95.3960  -286.87475
      143.1000  -646.62865
      214.6000  -1456.02350
      322.0000  -3280.96347
      482.9000  -7383.62287
      724.4000  -16622.29708
      1086.6000  -37410.52242
      1629.9000  -84189.28458
      2444.9000  -189457.13214
      3667.3000  -426302.23859
      5501.0000  -959250.52814
      8251.5000  -2158393.34692
      12377.3000  -4856543.83235
    </tableData>
  </table>

  <table name="C_POWER" type="internal">
    <tableData>
       0.0000    +0.02500
       0.0405    +0.02550
       0.0809    +0.02580
       0.1214    +0.02590
       0.1619    +0.02580
       0.2023    +0.02540
       0.2428    +0.02470
       0.2833    +0.02360
       0.3237    +0.02220
       0.3642    +0.02030
       0.4047    +0.01810
       0.4451    +0.01550
       0.4856    +0.01260
       0.5260    +0.00930
       0.5665    +0.00580
       0.5867    +0.00400
       0.6000    +0.00263
       0.6500    -0.00272
       0.7000    -0.00810
       0.7500    -0.01310
       0.8000    -0.01740
       0.8500    -0.02082
       0.9000    -0.02333
       0.9500    -0.02502
       1.0000    -0.02606
       1.0500    -0.02661
       1.1000    -0.02695
       1.1500    -0.02725
       1.2000    -0.02764
       1.4400    -0.03233
       1.7280    -0.04323
       2.0740    -0.06069
       2.4880    -0.08605
       2.9860    -0.12252
       3.5830    -0.17494
       4.3000    -0.25063
       5.1600    -0.36000
       6.1920    -0.51821
       7.4300    -0.74703
       8.9160    -1.07805
      10.6990    -1.55661
      12.8390    -2.24842
      15.4070    -3.24783
      18.4880    -4.69067
      22.1860    -6.77379
      26.6230    -9.77933
      31.9480   -14.11549
      38.3380   -20.36911
      46.0050   -29.38488
      55.2060   -42.38300
      66.2470   -61.11793
      79.4970   -88.12007
      95.3960  -127.02795
      143.1000  -286.37903
      214.6000  -644.92482
      322.0000  -1453.38376
      482.9000  -3270.95654
      724.4000  -7363.99825
      1086.6000  -16574.02112
      1629.9000  -37299.11631
      2444.9000  -83937.82967
      3667.3000  -188872.07418
      5501.0000  -424995.58619
      8251.5000  -956278.64035
      12377.3000  -2151702.21263
    </tableData>
  </table>
</propeller>
