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

    <!-- Relative, so that one slider means the same for every simulation (their own
         counts run 1..32, 1..1000 and 1..20000). -->
    <number id="amount" type="slider" arg="--amount %"
            _label="Amount of wax" _low-label="Less" _high-label="More"
            low="0.2" high="5.0" default="1.0"/>
   </vgroup>
   <vgroup>
    <select id="theme">
      <option id="astro"       _label="Astro: the classic"/>
      <option id="random"      _label="A different lamp each time (your own themes too)"
                               arg-set="--theme random"/>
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
      <option id="low"    _label="Quality: low (the cheapest)" arg-set="--quality low"/>
      <option id="medium" _label="Quality: medium" arg-set="--quality medium"/>
      <option id="high"   _label="Quality: high (3 to 6 times the CPU)"
                          arg-set="--quality high"/>
      <option id="ultra"  _label="Quality: ultra (12 to 32 times: fast machines only)"
                          arg-set="--quality ultra"/>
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
Lamps come from theme files, your own among them; the motion from simulation
backends. Costs are measured in the project's benchmark (docs/BENCHMARKS.md).

"Amount of wax" is relative to the quality's own amount; beyond what a
simulation holds (3D soft blobs: 32, 2D: 1000 bodies, 3D particles: 20000)
it is capped there, and the lamp says so on screen for a few seconds. Every
monitor shows a lamp of its own, already flowing when it starts.
  </_description>
</screensaver>
