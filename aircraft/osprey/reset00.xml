<?xml version="1.0"?>
<initialize name="reset00">
  <!--
    Airborne start of the Osprey stand-in: 60 m above flat ground at sea level, 25 m/s (82.021 ft/s),
    wings level, heading north. The adapter (cosim.fdm) trims from here.
  -->
  <vt unit="FT/SEC">      82.021 </vt>
  <latitude unit="DEG">   29.593978 </latitude>
  <longitude unit="DEG"> -95.163839 </longitude>
  <phi unit="DEG">         0.0 </phi>
  <theta unit="DEG">      -1.7 </theta>
  <alpha unit="DEG">      -1.7 </alpha>
  <psi unit="DEG">         0.0 </psi>
  <altitude unit="FT">   196.85 </altitude>
  <elevation unit="FT">    0.0 </elevation>
</initialize>
