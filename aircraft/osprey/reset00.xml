<?xml version="1.0"?>
<initialize name="reset00">
  <!--
    Airborne start of the Osprey stand-in: 60 m above flat ground at sea level, 25 m/s (82.021 ft/s),
    wings level, heading north. The adapter (cosim.plants.fdm) trims from here. The latitude is
    geodetic (JSBSim reads it as geocentric without type="geodetic": 0.1655 deg, 18 km, further north).
    Home, for both plants, is the ground point below this start (cosim.aircraft.start_point).
  -->
  <vt unit="FT/SEC">      82.021 </vt>
  <latitude unit="DEG" type="geodetic"> 29.593978 </latitude>
  <longitude unit="DEG"> -95.163839 </longitude>
  <phi unit="DEG">         0.0 </phi>
  <theta unit="DEG">      -1.7 </theta>
  <alpha unit="DEG">      -1.7 </alpha>
  <psi unit="DEG">         0.0 </psi>
  <altitude unit="FT">   196.85 </altitude>
  <elevation unit="FT">    0.0 </elevation>
</initialize>
