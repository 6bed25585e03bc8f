<!--
  The hydroarm robot alone, for MuJoCo's viewer:
    python -m mujoco.viewer --mjcf=models/arm.xml
  The model itself ships in the package, src/hydroarm/models/arm.xml; this file only
  includes it, so there is one copy of every number. Why: README.md here.
-->
<mujoco model="hydroarm">
  <include file="../src/hydroarm/models/arm.xml"/>
</mujoco>
