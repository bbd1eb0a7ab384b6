<?xml version="1.0" encoding="ISO-8859-1"?>

<!-- lavalamp's settings page in xscreensaver-settings: each control adds its option to the
     command line only when it differs from its default (docs/DESKTOP.md). -->
<screensaver name="lavalamp" _label="Lavalamp" gl="yes">

  <command arg="--root"/>

  <hgroup>
   <vgroup>
    <number id="delay" type="slider" arg="--delay %"
            _label="Frame rate" _low-label="Low" _high-label="High"
            low="0" high="100000" default="33333"
            convert="invert"/>

    <number id="speed" type="slider" arg="--time-scale %"
            _label="Speed" _low-label="Slow" _high-label="Fast"
            low="0.25" high="4.0" default="1.0"/>

    <number id="count" type="slider" arg="--count %"
            _label="Wax pieces (particles, bodies or blobs)"
            _low-label="Few" _high-label="Many"
            low="10" high="5000" default="1500"/>
   </vgroup>
   <vgroup>
    <select id="theme">
      <option id="astro"       _label="Astro: the classic"/>
      <option id="astro-baby"  _label="Small Astro"       arg-set="--theme astro-baby"/>
      <option id="cylinder"    _label="Cylinder"          arg-set="--theme cylinder"/>
      <option id="globe"       _label="Globe"             arg-set="--theme globe"/>
      <option id="jet"         _label="Jet rocket"        arg-set="--theme jet"/>
      <option id="night-light" _label="Night light"       arg-set="--theme night-light"/>
      <option id="tulip"       _label="Tulip"             arg-set="--theme tulip"/>
    </select>

    <select id="backend">
      <option id="theme"     _label="Simulation: the theme's"/>
      <option id="particles" _label="Simulation: 3D particles" arg-set="--backend particles"/>
      <option id="mesh"      _label="Simulation: 3D soft blobs" arg-set="--backend mesh"/>
      <option id="box2d"     _label="Simulation: 2D, lightest"  arg-set="--backend box2d"/>
    </select>

    <select id="quality">
      <option id="default" _label="Quality: the simulation's own"/>
      <option id="low"    _label="Quality: low"    arg-set="--quality low"/>
      <option id="medium" _label="Quality: medium" arg-set="--quality medium"/>
      <option id="high"   _label="Quality: high"   arg-set="--quality high"/>
      <option id="ultra"  _label="Quality: ultra"  arg-set="--quality ultra"/>
    </select>

    <select id="look">
      <option id="auto"  _label="Light: the renderer's choice"/>
      <option id="plain" _label="Light: plain (cheapest)" arg-set="--look plain"/>
      <option id="lit"   _label="Light: through the wax"  arg-set="--look lit"/>
      <option id="full"  _label="Light: and the liquid's shadow" arg-set="--look full"/>
    </select>

    <boolean id="diagnostics" _label="Diagnostic view" arg-set="--diagnostics"/>
    <boolean id="showfps"     _label="Show frame rate" arg-set="--fps"/>
   </vgroup>
  </hgroup>

  <_description>
A real-time 3D lava lamp: wax heated by the bulb rises from a pool, splits,
collides with other blobs without merging, cools, sinks and pools again.
Lamps come from theme files; the motion from simulation backends.

https://en.wikipedia.org/wiki/Lava_lamp
  </_description>
</screensaver>
