<?xml version="1.0"?>
<!--
  Osprey stand-in motor. JSBSim's FGElectric computes HP = power * throttle-pos-norm / 745.7 and hands the
  direct thruster HP * 550 ft.lbf/s; FGDirect (FGThruster's base Calculate) turns that into thrust without any
  spool, rpm or advance-ratio dynamics. So thrust_lbf = throttle * power_W * 550 / 745.7, instantly.
  The "power" below is therefore a thrust scale, not an electrical power:
    12.192 W * 550 / 745.7 = 8.99236 lbf = 40.000 N at full throttle (thrust/weight 0.58 for 7 kg); the
  value is 12.192005 rather than 12.192061 because JSBSim reads WATTS with a slightly different W/hp factor.
-->
<electric_engine name="osprey_motor">
  <power unit="WATTS"> 12.192005 </power>
</electric_engine>
