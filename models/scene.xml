<!--
  The hydroarm water scene, for MuJoCo's viewer:
    python -m mujoco.viewer --mjcf=models/scene.xml
  The model itself ships in the package, src/hydroarm/models/scene.xml (with arm.xml);
  this file only includes it, so there is one copy of every number. Why: README.md here.
-->
<mujoco model="hydroarm scene">
  <include file="../src/hydroarm/models/scene.xml"/>
</mujoco>
