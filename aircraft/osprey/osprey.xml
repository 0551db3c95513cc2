<?xml version="1.0"?>
<!--
  Osprey stand-in: a plausible small fixed-wing UAV for the plant of Tanyer, Tatlicioglu and Zergeroglu
  (Section 5, Eq. 40). The paper gives only the linear matrices at 25 m/s and 60 m; the physical data below
  are chosen (not measured) so that the paper's dimensional derivatives come out with ordinary
  nondimensional coefficients. See README.md ("The aircraft") for the derivation.

  Physical data (SI, as chosen):
    mass 7.0 kg; span 2.0 m; wing area 0.80 m^2 (aspect ratio 5); mean chord 0.40 m
    Ixx 0.50, Iyy 0.70, Izz 1.15 kg m^2, Ixz 0 (Izz ~ Ixx + Iyy, as for a flat mass distribution;
    scaled from small-UAV data such as the Aerosonde's, 13 kg / 2.9 m: 0.82, 1.14, 1.76)
    CG = aerodynamic reference point = thrust point, so the coefficients are about the CG and thrust makes
    no moment.
  Conventions: positive elevator is trailing edge down (nose-down moment), positive aileron rolls right,
  positive rudder yaws right (the paper's B_lat signs).
  The numbers inside <property value="..."> in the aerodynamics section are written by
  scripts/fit_aircraft.py; edit them there, not here.
-->
<fdm_config name="osprey" version="2.0" release="ALPHA">

  <fileheader>
    <author>rise-cosim</author>
    <description>Stand-in for the paper's Osprey UAV, fitted to its Eq. (40) at 25 m/s, 60 m.</description>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.80 </wingarea>
    <wingspan unit="M"> 2.0 </wingspan>
    <chord unit="M"> 0.40 </chord>
    <htailarea unit="M2"> 0.12 </htailarea>
    <htailarm unit="M"> 0.90 </htailarm>
    <vtailarea unit="M2"> 0.06 </vtailarea>
    <vtailarm unit="M"> 0.90 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.50 </ixx>
    <iyy unit="KG*M2"> 0.70 </iyy>
    <izz unit="KG*M2"> 1.15 </izz>
    <ixz unit="KG*M2"> 0.0 </ixz>
    <emptywt unit="KG"> 7.0 </emptywt>
    <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <!--
      Ballast for mass and inertia dispersions (cosim.plants.fdm.JSBSimFDM.set_mass_properties): weightless
      here, so the nominal aircraft is unchanged. Index 0 sits at the CG, 1-6 are pairs at +-0.5 m along the
      structural x, y and z axes. The adapter writes inertia/pointmass-weight-lbs[i]; the weights are
      bookkeeping, not parts, and may be negative (a lighter or less inert aircraft): only the totals act.
    -->
    <pointmass name="ballast-centre"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location> </pointmass>
    <pointmass name="ballast-x-fore"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> -0.5 </x> <y> 0.0 </y> <z> 0.0 </z> </location> </pointmass>
    <pointmass name="ballast-x-aft"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> 0.5 </x> <y> 0.0 </y> <z> 0.0 </z> </location> </pointmass>
    <pointmass name="ballast-y-left"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> 0.0 </x> <y> -0.5 </y> <z> 0.0 </z> </location> </pointmass>
    <pointmass name="ballast-y-right"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> 0.0 </x> <y> 0.5 </y> <z> 0.0 </z> </location> </pointmass>
    <pointmass name="ballast-z-down"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> -0.5 </z> </location> </pointmass>
    <pointmass name="ballast-z-up"> <weight unit="KG"> 0.0 </weight>
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.5 </z> </location> </pointmass>
  </mass_balance>

  <!-- Three skid points so that a departure ends on the ground (at 0 m) instead of below it. -->
  <ground_reactions>
    <contact type="STRUCTURE" name="NOSE">
      <location unit="M"> <x> -0.5 </x> <y> 0.0 </y> <z> 0.15 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_WING">
      <location unit="M"> <x> 0.2 </x> <y> -1.0 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_WING">
      <location unit="M"> <x> 0.2 </x> <y> 1.0 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>
  </ground_reactions>

  <!--
    Propulsion: one electric engine with a direct thruster (see osprey_motor.xml), so that thrust follows
    fcs/throttle-cmd-norm with no dynamics, as the paper's thrust column does: 0..40 N for throttle 0..1.
    An engine is also what jsbsim.FGLinearization needs to run at all.
  -->
  <propulsion>
    <engine file="osprey_motor">
      <feed>0</feed>
      <thruster file="osprey_direct">
        <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 0.0 </yaw> </orient>
      </thruster>
    </engine>
    <tank type="FUEL">
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <capacity unit="LBS"> 0.001 </capacity>
      <contents unit="LBS"> 0.0 </contents>
    </tank>
  </propulsion>

  <!--
    Flight controls: each surface is command + trim (each normalised, sum clipped to +-1) times 25 deg
    (0.436332 rad). The trim routine writes the elevator into fcs/pitch-trim-cmd-norm, aileron into
    fcs/roll-trim-cmd-norm, rudder into fcs/yaw-trim-cmd-norm. Throttle is JSBSim's own
    fcs/throttle-cmd-norm -> fcs/throttle-pos-norm (clipped 0..1).
  -->
  <flight_control name="osprey">
    <channel name="Pitch">
      <summer name="fcs/pitch-sum-norm">
        <input>fcs/elevator-cmd-norm</input>
        <input>fcs/pitch-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <pure_gain name="fcs/elevator-pos">
        <input>fcs/pitch-sum-norm</input>
        <gain> 0.436332 </gain>
        <output>fcs/elevator-pos-rad</output>
      </pure_gain>
    </channel>
    <channel name="Roll">
      <summer name="fcs/roll-sum-norm">
        <input>fcs/aileron-cmd-norm</input>
        <input>fcs/roll-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <pure_gain name="fcs/aileron-pos">
        <input>fcs/roll-sum-norm</input>
        <gain> 0.436332 </gain>
        <output>fcs/left-aileron-pos-rad</output>
      </pure_gain>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/yaw-sum-norm">
        <input>fcs/rudder-cmd-norm</input>
        <input>fcs/yaw-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <pure_gain name="fcs/rudder-pos">
        <input>fcs/yaw-sum-norm</input>
        <gain> 0.436332 </gain>
        <output>fcs/rudder-pos-rad</output>
      </pure_gain>
    </channel>
  </flight_control>

  <aerodynamics file="osprey_aero.xml"/>

</fdm_config>
