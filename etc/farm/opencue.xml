<?xml version="1.0"?>
<!DOCTYPE spec PUBLIC "SPI Cue Specification Language" "http://localhost:8080/spcue/dtd/cjsl-1.12.dtd">
<!--
  litblit as an OpenCue job (Cue job spec, cjsl 1.12). One layer; Cuebot
  splits <range> into frames of <chunk> frames each and replaces
  #FRAME_START# and #FRAME_END# in <cmd> with each chunk's first and last
  frame, so every RQD frame renders one chunk with the litblit worker
  contract (render JOB.json, range A-B, output DIR, plain progress).

  What to set: show, shot and user (your facility's); the job file and the
  output folder in <cmd> (on storage every render host sees); <range>
  (0-based frames: 0-31 for a 32-frame job); <chunk> (frames per task);
  <cores> and <memory> per frame. A frame fails when litblit exits
  non-zero; a retried one skips the frames already present and valid in
  the output folder. The folder's litblit.json records the job its frames
  belong to: a frame of another job on that folder exits 2 (a new folder,
  or litblit's overwrite flag).

  Submit with pycue:
    python3 -c 'import opencue; opencue.api.launchSpec(open("etc/farm/opencue.xml").read())'
  or with CueGUI / cuesubmit where your site uses them.
-->
<spec>
  <facility>local</facility>
  <show>testing</show>
  <shot>litblit</shot>
  <user>render</user>
  <job name="litblit_render">
    <paused>false</paused>
    <priority>100</priority>
    <maxretries>2</maxretries>
    <autoeat>false</autoeat>
    <env/>
    <layers>
      <layer name="render" type="Render">
        <cmd>litblit render /shared/shot/job.json --range #FRAME_START#-#FRAME_END# -o /shared/shot/out --progress plain</cmd>
        <range>0-31</range>
        <chunk>10</chunk>
        <cores>2</cores>
        <memory>2g</memory>
        <services>
          <service>shell</service>
        </services>
      </layer>
    </layers>
  </job>
  <depends/>
</spec>
