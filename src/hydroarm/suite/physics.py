"""``ArmPhysics``: the MuJoCo plant as a dm_control ``Physics`` with named readouts.

Every readout states its frame and unit. Joint quantities are in chain order
(joint1..3 of the paper's arm; any arm's hinge joints, :meth:`ArmPhysics.for_arm`).
"""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import engine, index, wrapper
from dm_control.rl import control

from hydroarm import plant

#: MuJoCo's state spec of a recorded row's start: time, qpos, qvel, in that order
_TIME_QPOS_QVEL = (
    mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL
)


def _consecutive(addresses: np.ndarray) -> slice | np.ndarray:
    """``addresses`` as a slice where they are consecutive (a view), else themselves."""
    first = int(addresses[0]) if len(addresses) else 0
    if np.array_equal(addresses, np.arange(first, first + len(addresses))):
        return slice(first, first + len(addresses))
    return addresses


class ArmPhysics(dm_mujoco.Physics):
    """The arm's physics with readouts in the base (world) frame.

    ``step(nstep)`` advances the plant in one native call. When a recorder is set
    (:meth:`start_recording`), it keeps the state and sensors of every
    ``record_every``-th step.
    """

    _record_every: int = 0
    _records: list[np.ndarray] | None = None
    #: the arm's joints, tool site and motors (the paper's arm by default;
    #: :meth:`for_arm` sets those of any arm)
    joint_names: tuple[str, ...] = plant.JOINT_NAMES
    tool_site: str = "tool"
    motor_names: tuple[str, ...] = plant.JOINT_NAMES

    def for_arm(
        self, joints: tuple[str, ...], tool_site: str, motors: tuple[str, ...]
    ) -> ArmPhysics:
        """Read the arm of these joints (n), tool site and motors (n); returns self."""
        self.joint_names, self.tool_site, self.motor_names = joints, tool_site, motors
        self._addresses = None
        self._reads = None
        return self

    _addresses: tuple[np.ndarray, np.ndarray, int, np.ndarray] | None = None
    _named: engine.NamedIndexStructs | None = None

    def _reload_from_data(self, data: wrapper.MjData) -> None:
        """dm_control's ``Physics._reload_from_data``, with the named indexing made lazily.

        dm_control builds named indexers for every field of the model and the data of
        each new physics (about 7 ms: every episode builds one, and that is a twentieth
        of the paper arm's episode); the arm's readouts use indices looked up once and
        only some tasks (the vehicle's) index by name, so :attr:`named` builds them on
        first use. The rest is dm_control's (unchanged since its 1.0.5; a test holds
        the attributes it sets equal).
        """
        if not isinstance(data, wrapper.MjData):
            raise TypeError(f"Expected wrapper.MjData. Got: {type(data)}.")
        self._data = data
        # dm_control's preallocated arrays for its check of MuJoCo's warnings per step
        self._warnings = self.data.warning.number
        self._warnings_before = np.empty_like(self._warnings)
        self._new_warnings = np.empty(dtype=bool, shape=(len(self._warnings),))
        with self._contexts_lock:
            if self._contexts:
                self._free_rendering_contexts()
        try:
            self.after_reset()
        except control.PhysicsError as e:
            engine.logging.warning(e)  # dm_control's logger (absl), as dm_control does
        self._named = None
        self._views = None
        self._reads = None

    @property
    def named(self) -> engine.NamedIndexStructs:
        """dm_control's named indexing of the model and data, built on first use."""
        if self._named is None:
            axis_indexers = index.make_axis_indexers(self.model)
            self._named = engine.NamedIndexStructs(
                model=index.struct_indexer(self.model, "mjmodel", axis_indexers),
                data=index.struct_indexer(self.data, "mjdata", axis_indexers),
            )
        return self._named

    def _index(self) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
        """(qpos addresses (n,), dof addresses (n,), tool site id, actuator ids (n,)).

        Looked up by name once (the readouts run every control period; dm_control's
        named indexing costs more than the reads).
        """
        if self._addresses is None:
            m = self.model.ptr
            joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in self.joint_names]
            motors = [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in self.motor_names
            ]
            site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self.tool_site)
            missing = [
                name
                for name, i in zip(
                    (*self.joint_names, *self.motor_names, self.tool_site),
                    (*joints, *motors, site),
                    strict=True,
                )
                if i < 0
            ]
            if missing:
                raise KeyError(f"the model has no element named {missing}")
            self._addresses = (
                m.jnt_qposadr[joints].copy(),
                m.jnt_dofadr[joints].copy(),
                site,
                np.array(motors),
            )
        return self._addresses

    _reads: tuple | None = None

    def _readouts(self) -> tuple:
        """(qpos, its joints' entries, qvel, its joints' entries, the tool's position).

        Views of the data and the selections of the joints, made once per data and
        arm (:meth:`for_arm`): the joint angles are read twice every control period,
        and a slice of a view made once costs a fraction of dm_control's attribute
        read and an index array's gather (the joints' entries are a slice where their
        addresses are consecutive, as in a chain's model).
        """
        if self._reads is None:
            qposadr, dofadr, site, _ = self._index()
            d = self.data.ptr
            self._reads = (
                d.qpos,
                _consecutive(qposadr),
                d.qvel,
                _consecutive(dofadr),
                d.site_xpos[site],
            )
        return self._reads

    def joint_angles(self) -> np.ndarray:
        """Joint angles q (n,) [rad]."""
        qpos, joints = self._readouts()[:2]
        return qpos[joints].copy()

    def joint_velocities(self) -> np.ndarray:
        """Joint velocities q̇ (n,) [rad/s]."""
        _, _, qvel, joints, _ = self._readouts()
        return qvel[joints].copy()

    def tool_position(self) -> np.ndarray:
        """Tool-tip position (3,) [m], base frame."""
        return self._readouts()[4].copy()

    def joint_torques(self) -> np.ndarray:
        """Torque each actuator applies to its joint (n,) [N·m] (after lag, gear, efficiency)."""
        return self.data.actuator_force[self._index()[3]]

    def motor_commands(self) -> np.ndarray:
        """Motor torque commands, the controls (n,) [N·m, motor side]."""
        return self.data.ctrl.copy()

    def current(self) -> np.ndarray:
        """Water current velocity (3,) [m/s], base frame (``opt.wind``)."""
        return self.model.opt.wind.copy()

    # --- recording -------------------------------------------------------------------

    _views: tuple | None = None
    #: a recorded row's time, qpos and qvel: 1 + nq + nv (set with :attr:`_views`)
    _state_width: int = 0

    def _stepping(self) -> tuple:
        """(MjModel, MjData, qpos, qvel, sensordata, warning counts): MuJoCo's own.

        The arrays are views of the data, made once per data (dm_control's wrapper
        and MuJoCo's bindings make a new view at each attribute read, and the
        recording reads them every chunk); :meth:`_reload_from_data` drops them.
        """
        if self._views is None:
            m, d = self.model.ptr, self.data.ptr
            self._views = (m, d, d.qpos, d.qvel, d.sensordata, self._warnings)
            self._state_width = 1 + m.nq + m.nv
        return self._views

    def start_recording(self, every: int) -> None:
        """Keep every ``every``-th plant step from now on (see :meth:`records`)."""
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self._record_every = int(every)
        self._records = []

    def records(self) -> np.ndarray:
        """Recorded rows (K, 1 + nq + nv + nsensordata): time, qpos, qvel, sensordata.

        Row j holds the state at the start of a plant step and the sensor values
        computed there, for every ``every``-th step since :meth:`start_recording`.
        """
        if not self._records:
            return np.zeros((0, 1 + self.model.nq + self.model.nv + self.model.nsensordata))
        return np.concatenate(self._records, axis=0)

    def step_controls(self, nstep: int) -> np.ndarray | None:
        """The controls (nstep, nu) of the next ``nstep`` steps, or None: ``data.ctrl`` held.

        The arm's plant holds its controls over a period (None); a subclass whose
        actuators change within it (the UVMS's ``"article"`` thrusters) returns them.
        """
        return None

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` plant steps with the current controls, in native calls.

        While recording, the steps run in chunks of ``record_every``: before each
        chunk the state (time, qpos, qvel) is kept, and after its first step the
        sensor values that step computed at that state (``mj_step`` evaluates the
        sensors at the state it starts from). The same steps as one ``mj_step`` of
        ``nstep``, and cheaper than ``mujoco.rollout``'s per-step state copies.
        Controls that change within the steps (:meth:`step_controls`) are set step by
        step, one ``mj_step`` each.
        """
        controls = self.step_controls(nstep)
        if self._records is None:
            if controls is None:
                super().step(nstep)
                return
            for row in controls:
                self.data.ctrl[:] = row
                super().step(1)
            return
        m, d, qpos, qvel, sensordata, warnings = self._stepping()
        every = self._record_every
        starts = range(0, nstep, every)
        rows = np.empty((len(starts), self._state_width + len(sensordata)))
        state, sensors = slice(0, self._state_width), slice(self._state_width, None)
        # dm_control's check of MuJoCo's warnings (check_invalid_state), its common case
        # inline: the counts' bytes unchanged over the steps mean no new warning, and
        # only a change runs dm_control's own comparison and error (its generator and
        # element-wise numpy comparison cost several microseconds every control period)
        before = warnings.tobytes()
        for j, start in enumerate(starts):
            row = rows[j]
            # time, qpos, qvel in one copy (cheaper than three slice assignments)
            mujoco.mj_getState(m, d, row[state], _TIME_QPOS_QVEL)
            if controls is not None:
                d.ctrl[:] = controls[start]
            mujoco.mj_step(m, d)
            row[sensors] = sensordata
            rest = min(every, nstep - start) - 1
            if controls is None:
                if rest:
                    mujoco.mj_step(m, d, rest)
                continue
            for k in range(start + 1, start + 1 + rest):
                d.ctrl[:] = controls[k]
                mujoco.mj_step(m, d)
        if warnings.tobytes() != before:
            self._check_new_warnings(np.frombuffer(before, dtype=warnings.dtype))
        # the derived quantities (positions, sensors) of the state reached
        mujoco.mj_forward(m, d)
        self._records.append(rows)

    def _check_new_warnings(self, before: np.ndarray) -> None:
        """dm_control's ``check_invalid_state`` over steps that started with ``before``.

        Its own comparison, message and ``suppress_physics_errors`` handling: the
        counts are set back to ``before`` while it takes them as its start, then
        restored.
        """
        now = self._warnings.copy()
        self._warnings[:] = before
        with self.check_invalid_state():
            self._warnings[:] = now
