<?xml version="1.0" encoding="UTF-8"?>
<!-- AppStream metadata: how software centres list the program. -->
<component type="desktop-application">
  <id>io.github.lavalamp</id>
  <metadata_license>MIT</metadata_license>
  <project_license>MIT</project_license>
  <name>Lava Lamp</name>
  <summary>A real-time 3D lava lamp for the desktop</summary>
  <developer_name>the lavalamp authors</developer_name>
  <description>
    <p>
      Wax heated by the bulb rises from a pool, splits, collides with other blobs without
      merging, cools, sinks and pools again. The lamp glows and lights what is around it.
    </p>
    <p>
      It runs as a small borderless desk widget (drag it to move it, right-click for its
      menu), in a window, fullscreen as a screensaver, as an xscreensaver hack with its own
      settings page, or headless, writing PNG images. Lamps come from theme files; the motion
      comes from simulation backends: 3D particles, 3D soft blobs, or a light 2D model.
    </p>
  </description>
  <launchable type="desktop-id">lavalamp.desktop</launchable>
  <icon type="stock">lavalamp</icon>
  <categories>
    <category>Game</category>
    <category>Amusement</category>
  </categories>
  <keywords>
    <keyword>lava</keyword>
    <keyword>lamp</keyword>
    <keyword>widget</keyword>
    <keyword>screensaver</keyword>
  </keywords>
  <provides>
    <binary>lavalamp</binary>
  </provides>
  <content_rating type="oars-1.1"/>
  <releases>
    <release version="0.1.0" date="2026-12-14"/>
  </releases>
</component>
