"""The MuJoCo world served as a dVRK with two PSMs and a RealSense on the ECM.

:class:`SimNode` runs a :class:`autosurg.sim.SimWorld` in real time and speaks the topics a
dVRK 2.x console and the RealSense ROS driver speak (see :mod:`.arm` and :mod:`.camera`):

* per arm (``/PSM1``, ``/PSM2``), every 10 ms: ``measured_cp``, ``setpoint_cp`` (in the base
  frame), ``local/measured_cp``, ``local/setpoint_cp`` (in the arm's own ``PSM1_base``
  frame, the remote centre of motion), ``measured_js``, ``setpoint_js``,
  ``jaw/measured_js``, ``jaw/setpoint_js``; ``operating_state`` latched, sent on change;
* per arm, commands: ``servo_cp``, ``move_cp`` (PoseStamped in the base frame; ``move_cp``
  is followed through the same joint-rate-limited set-points, a joint-space motion),
  ``servo_jp``, ``move_jp``, ``jaw/servo_jp``, ``jaw/move_jp`` (a goal <= 0 closes the jaw
  to grasp, above 0 opens it), ``state_command`` (enable, disable, home, unhome, pause,
  resume), ``hold`` (std_msgs/Empty: stay at the measured pose), ``set_base_frame``
  (PoseStamped: the base frame's pose, ``measured_cp = base x local/measured_cp``; default:
  the arm's remote centre in the ``world`` frame, so ``measured_cp`` is in ``world``);
* camera (``/camera``): ``color/image_raw`` (rgb8), ``aligned_depth_to_color/image_raw``
  (32FC1 m), ``color/camera_info``, every ``camera_period`` s, rendered in a thread from a
  copy of the physics state taken at the frame's stamp (the physics never waits for it);
* simulator (``/sim``): ``remove_calibration_target`` (std_msgs/Empty: the targets on the
  tools, built when the profile has errors, come off after the calibration at start),
  ``fault`` (crtk_msgs/StringStamped, a fault SPEC as for
  ``autosurg run --faults``, times relative to now) and ``ground_truth`` (StringStamped,
  JSON of where every ring is and who holds it, latched, once a second and at the end).

Goals are obeyed only when the arm is ENABLED and homed, as on a dVRK (a goal otherwise is
counted in :attr:`SimNode.ignored` and warned about once). Arms start DISABLED and not homed;
``home`` takes :data:`HOMING_S` s (busy), then the arm is homed where it stands.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from autosurg.world import ARMS, RING_COLOURS, Pose

from .arm import READING_PERIOD
from .camera import DEFAULT_TOPICS
from .convert import camera_info_msg, image_msg, joint_msg, msg_pose, pose_msg
from .names import NAMESPACES

HOMING_S = 0.2
JOINT_NAMES = ("outer_yaw", "outer_pitch", "outer_insertion", "outer_roll", "outer_wrist_pitch", "outer_wrist_yaw")


class _CameraView:
    """The world as the camera process sees one instant: a twin world's model and data set
    to the physics state it was sent; the fault windows of that instant as sent."""

    def __init__(self, world: Any) -> None:
        self._world = world
        self.data = world.data
        self.time = 0.0
        self.occluded: set[str] = set()
        self.dropped = False

    def set_state(self, t: float, qpos: np.ndarray, mocap_pos: np.ndarray, mocap_quat: np.ndarray) -> None:
        d = self.data
        d.qpos[:], d.mocap_pos[:], d.mocap_quat[:] = qpos, mocap_pos, mocap_quat
        d.time = t
        d.qvel[:] = 0.0
        mujoco.mj_forward(self._world.model, d)
        self.time = t

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)

    def frame_dropped(self, t: float | None = None) -> bool:
        return self.dropped

    def occluded_rings(self, t: float | None = None) -> set[str]:
        return set(self.occluded)


def camera_process(spec: dict, conn: Any) -> None:
    """The camera of a :class:`SimNode` in its own process (rendering and the stereo model
    would otherwise take the physics loop's interpreter lock for about 70 ms a frame): a
    twin world (same scenario, error model and seed: the same camera errors) renders each
    state the node sends and publishes the RealSense topics from its own ROS node."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    # Mesa's software renderer would otherwise spread each frame over every core, starving
    # the physics loop of the node (measured: 65 % of real time with it, 95 % without)
    os.environ.setdefault("LP_NUM_THREADS", "1")
    from .clock import normal_priority

    normal_priority()  # rendering is no control loop: never real-time
    with contextlib.suppress(OSError):  # not allowed: the camera runs at the usual priority
        os.nice(-5)  # but a camera keeps its frame rate on a loaded machine, if allowed
    from autosurg.sim import SimWorld
    from autosurg.sim.camera import SimCamera

    from .ros1 import ros1_transport

    world = SimWorld(
        spec["scenario"], seed=spec["seed"], realism=spec["realism"], calibration_target=spec["targets"] or False
    )
    view = _CameraView(world)
    cam = SimCamera(view, seed=spec["seed"])
    tr = ros1_transport("autosurg_sim_camera", anonymous=False)
    topics = spec["topics"]
    pub = {k: tr.publisher(topics[k], "sensor_msgs/Image") for k in ("color", "depth")}
    pub["info"] = tr.publisher(topics["info"], "sensor_msgs/CameraInfo")
    fid = "camera_color_optical_frame"
    conn.send("ready")
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            t, wall, qpos, mocap_pos, mocap_quat, occluded, dropped, removed = msg
            if removed and world.calibration_arms:
                world.remove_calibration_target()
            view.set_state(t, qpos, mocap_pos, mocap_quat)
            view.occluded, view.dropped = set(occluded), bool(dropped)
            frame = cam.capture()
            if frame is not None:
                pub["color"](image_msg(tr, frame.rgb, wall, fid, "rgb8"))
                pub["depth"](image_msg(tr, frame.depth.astype(np.float32), wall, fid, "32FC1"))
            pub["info"](camera_info_msg(tr, cam.intrinsics, wall, fid))
            conn.send("frame" if frame is not None else "dropped")
    except (EOFError, OSError):
        pass
    finally:
        cam.close()


class _ArmPort:
    """One arm's CRTK state in the node."""

    def __init__(self, node: SimNode, arm: str) -> None:
        self.arm, self.ns = arm, NAMESPACES[arm]
        self.sim = node.world.arms[arm]
        self.T_world_rcm = node.world.layout.T_world_rcm[arm]  # nominal: what the robot believes
        self.T_ref_base = self.T_world_rcm.copy()  # base frame in its reference frame
        self.base_frame_id = "world"
        self.state, self.homed, self.busy = "DISABLED", False, False
        self.homing_until = math.inf
        self.sent_state: tuple | None = None

    # frames: world (the simulator's) -> base (measured_cp) -> local (the RCM, PSM1_base)
    def world_to_base(self, T_world: np.ndarray) -> np.ndarray:
        return self.T_ref_base @ np.linalg.inv(self.T_world_rcm) @ T_world

    def base_to_world(self, T_base: np.ndarray) -> np.ndarray:
        return self.T_world_rcm @ np.linalg.inv(self.T_ref_base) @ T_base

    @property
    def ready(self) -> bool:
        return self.state == "ENABLED" and self.homed and not self.busy


class SimNode:
    """A simulated dVRK over ROS (see the module docstring).

    Parameters
    ----------
    world : autosurg.sim.SimWorld (built without a calibration target)
    transport : :class:`~.transport.Transport`
    camera_period : s between camera frames (0: no camera)
    parse_faults : SPEC -> tuple of :class:`autosurg.sim.Fault` for the ``/sim/fault`` topic
    camera_topics : ``{"color", "depth", "info"}`` names (default realsense-ros's)
    sync_readings : publish the readings from the physics thread itself (rospy's synchronous
        publishing, the default) rather than through a writer thread per subscriber
    """

    def __init__(
        self,
        world: Any,
        transport: Any,
        camera_period: float = 0.1,
        parse_faults: Callable[[str], tuple] | None = None,
        camera_topics: dict[str, str] | None = None,
        sync_readings: bool = True,
    ) -> None:
        self.world, self.tr = world, transport
        self.camera_period = float(camera_period)
        self.parse_faults = parse_faults
        self.topics = {**DEFAULT_TOPICS, **(camera_topics or {})}
        self.ports = {a: _ArmPort(self, a) for a in ARMS}
        self._inbox: list[Callable[[], None]] = []
        self._inbox_lock = threading.Lock()
        self.ignored = 0
        self._warned: set[str] = set()
        self.ticks = 0
        self.overruns = 0
        self.frames = 0
        self.fault_messages: list[str] = []
        self._stop = threading.Event()
        self.max_gap = 0.0  # longest time between two publications of the readings after the first second (s)
        self._last_pub: float | None = None
        self._pubs: dict[str, Callable[[Any], None]] = {}

        # the readings are written to the sockets by the physics thread itself (rospy's
        # synchronous publishing): with a writer thread per topic and subscriber, each of the
        # 16 readings of a tick waits for the interpreter lock once more before it leaves
        # (measured in the node alone: see sync_readings in the README's ROS section); a
        # subscriber that stops reading only fills its socket's buffer (seconds of readings)
        queue = None if sync_readings else 1

        def pub(topic: str, kind: str, latch: bool = False) -> None:
            self._pubs.setdefault(topic, transport.publisher(topic, kind, latch=latch, queue_size=queue))

        for p in self.ports.values():
            ns = p.ns
            for t in ("measured_cp", "setpoint_cp", "local/measured_cp", "local/setpoint_cp"):
                pub(f"{ns}/{t}", "geometry_msgs/PoseStamped")
            for t in ("measured_js", "setpoint_js", "jaw/measured_js", "jaw/setpoint_js"):
                pub(f"{ns}/{t}", "sensor_msgs/JointState")
            pub(f"{ns}/operating_state", "crtk_msgs/OperatingState", latch=True)
            for t in ("servo_cp", "move_cp"):
                transport.subscribe(f"{ns}/{t}", "geometry_msgs/PoseStamped", self._queue(self._goal_cp, p))
            for t in ("servo_jp", "move_jp"):
                transport.subscribe(f"{ns}/{t}", "sensor_msgs/JointState", self._queue(self._goal_jp, p))
            for t in ("jaw/servo_jp", "jaw/move_jp"):
                transport.subscribe(
                    f"{ns}/{t}", "sensor_msgs/JointState", self._queue(self._goal_jaw, p), queue_size=10
                )
            transport.subscribe(
                f"{ns}/state_command", "crtk_msgs/StringStamped", self._queue(self._state_command, p), queue_size=10
            )
            transport.subscribe(f"{ns}/hold", "std_msgs/Empty", self._queue(self._hold, p), queue_size=10)
            transport.subscribe(
                f"{ns}/set_base_frame", "geometry_msgs/PoseStamped", self._queue(self._set_base, p), queue_size=10
            )
        pub("/sim/ground_truth", "crtk_msgs/StringStamped", latch=True)
        self.targets_removed = False
        transport.subscribe("/sim/remove_calibration_target", "std_msgs/Empty", self._queue(self._remove_targets, None))
        transport.subscribe("/sim/fault", "crtk_msgs/StringStamped", self._queue(self._fault, None), queue_size=10)

    # ------------------------------------------------------------------ commands (applied in the physics thread)
    def _queue(self, handler: Callable[[Any, Any], None], port: Any) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            with self._inbox_lock:
                self._inbox.append(lambda: handler(port, msg))

        return callback

    def _refuse(self, port: _ArmPort, what: str) -> bool:
        if port.ready:
            return False
        self.ignored += 1
        if port.ns not in self._warned:
            self._warned.add(port.ns)
            print(
                f"autosurg sim-node: {port.ns} ignored {what}: it is {port.state}, "
                f"{'homed' if port.homed else 'not homed'}{', busy' if port.busy else ''}.",
                flush=True,
            )
        return True

    def _goal_cp(self, port: _ArmPort, msg: Any) -> None:
        if self._refuse(port, "a cartesian goal"):
            return
        try:
            T = port.base_to_world(msg_pose(msg).as_matrix())
            port.sim.servo_pose(Pose.from_matrix(T))
        except ValueError:  # unreachable or malformed: the dVRK refuses it too
            self.ignored += 1

    def _goal_jp(self, port: _ArmPort, msg: Any) -> None:
        if self._refuse(port, "a joint goal") or len(msg.position) != 6:
            return
        port.sim.servo_joints(np.array(msg.position, float))

    def _goal_jaw(self, port: _ArmPort, msg: Any) -> None:
        if self._refuse(port, "a jaw goal") or len(msg.position) != 1:
            return
        if msg.position[0] <= 0.0:
            port.sim.close_jaw()
        else:
            port.sim.open_jaw()

    def _hold(self, port: _ArmPort, msg: Any) -> None:
        port.sim.servo_joints(port.sim.measured_joints())

    def _set_base(self, port: _ArmPort, msg: Any) -> None:
        try:
            port.T_ref_base = msg_pose(msg).as_matrix()
            port.base_frame_id = msg.header.frame_id or "world"
        except ValueError:
            pass

    def _state_command(self, port: _ArmPort, msg: Any) -> None:
        c = msg.string
        if c == "enable":
            port.state = "ENABLED"
        elif c == "disable":
            port.state = "DISABLED"
        elif c == "pause" and port.state == "ENABLED":
            port.state = "PAUSED"
        elif c == "resume" and port.state == "PAUSED":
            port.state = "ENABLED"
        elif c == "home" and port.state == "ENABLED":
            port.busy, port.homing_until = True, self.world.time + HOMING_S
        elif c == "unhome":
            port.homed = False

    def _remove_targets(self, port: Any, msg: Any) -> None:
        self.world.remove_calibration_target()
        self.targets_removed = True

    def _fault(self, port: Any, msg: Any) -> None:
        if self.parse_faults is None:
            return
        try:
            faults = self.parse_faults(msg.string)
        except ValueError as exc:  # InputError is a ValueError
            self.fault_messages.append(f"refused fault {msg.string!r}: {exc}")
            return
        now = self.world.time
        for f in faults:
            if f.at_time is not None:
                f = dataclasses.replace(f, at_time=now + f.at_time)
            self.world.faults.add(f)
            self.fault_messages.append(f"added fault {f}")

    # ------------------------------------------------------------------ publishing
    def _publish_arm(self, port: _ArmPort, now: float) -> None:
        w, sim, ns, P = self.world, port.sim, port.ns, self._pubs
        st = w.arms_state[port.arm]
        # what SimArm.measured_pose() and goal_pose() say, as the matrices themselves (no
        # round trip through a quaternion: the node publishes 16 poses a tick)
        T_meas = st.kin.forward(w.measured_joints(port.arm))
        T_goal = st.kin.forward(st.q_goal)
        inv_rcm = np.linalg.inv(port.T_world_rcm)
        P[f"{ns}/measured_cp"](pose_msg(self.tr, port.world_to_base(T_meas), now, port.base_frame_id))
        P[f"{ns}/setpoint_cp"](pose_msg(self.tr, port.world_to_base(T_goal), now, port.base_frame_id))
        local = f"{ns.strip('/')}_base"
        P[f"{ns}/local/measured_cp"](pose_msg(self.tr, inv_rcm @ T_meas, now, local))
        P[f"{ns}/local/setpoint_cp"](pose_msg(self.tr, inv_rcm @ T_goal, now, local))
        P[f"{ns}/measured_js"](joint_msg(self.tr, sim.measured_joints(), now, JOINT_NAMES))
        P[f"{ns}/setpoint_js"](joint_msg(self.tr, w.arms_state[port.arm].q_set, now, JOINT_NAMES))
        P[f"{ns}/jaw/measured_js"](joint_msg(self.tr, [sim.jaw_angle()], now, ("jaw",)))
        P[f"{ns}/jaw/setpoint_js"](joint_msg(self.tr, [w.arms_state[port.arm].jaw_set], now, ("jaw",)))
        state = (port.state, port.homed, port.busy)
        if state != port.sent_state:
            msg = self.tr.message("crtk_msgs/OperatingState")()
            msg.header.stamp = self.tr.stamp(now)
            msg.state, msg.is_homed, msg.is_busy = state
            P[f"{ns}/operating_state"](msg)
            port.sent_state = state

    def ground_truth(self) -> dict:
        """Where each ring in play is (peg or None, holders, centre in mm), simulated time."""
        w = self.world
        rings = {
            c: {
                "peg": w.ring_peg(c),
                "held_by": list(w.ring_holders(c)),
                "centre_mm": [round(float(v) * 1000, 2) for v in w.ring_transform(c)[:3, 3]],
            }
            for c in RING_COLOURS
            if w.ring_in_play(c)
        }
        done = all(r["peg"] == c and not r["held_by"] for c, r in rings.items())
        return {
            "time": round(w.time, 3),
            "wall": time.time(),
            "rings": rings,
            "task_done": done,
            "fault_log": [{"time": r.time, "kind": r.kind, "detail": r.detail, "fired": r.fired} for r in w.faults.log],
            "ignored_goals": self.ignored,
            "overruns": self.overruns,
            "frames": self.frames,
            "max_publish_gap_ms": round(self.max_gap * 1000, 2),
        }

    def _publish_truth(self, now: float) -> None:
        msg = self.tr.message("crtk_msgs/StringStamped")()
        msg.header.stamp, msg.string = self.tr.stamp(now), json.dumps(self.ground_truth())
        self._pubs["/sim/ground_truth"](msg)

    # ------------------------------------------------------------------ camera process
    def _start_camera(self) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # no fork of rospy's threads or a GL context
        self._cam_conn, child = ctx.Pipe()
        w = self.world
        spec = {
            "scenario": w.scenario,
            "realism": w.realism,
            "seed": w.seed,
            "topics": self.topics,
            "targets": w.calibration_arms,
        }
        self._cam_proc = ctx.Process(target=camera_process, args=(spec, child), name="sim-camera", daemon=True)
        self._cam_proc.start()
        self._cam_ready = False
        self._cam_next = time.time()

    def _camera_tick(self, now: float) -> None:
        """Hand the camera process the state of this tick when it is idle and a frame is due."""
        conn = self._cam_conn
        while conn.poll():
            msg = conn.recv()
            self._cam_ready = True
            self.frames += int(msg == "frame")
        if not self._cam_ready or now < self._cam_next:
            return
        w = self.world
        d = w.data
        conn.send(
            (
                w.time,
                now,
                d.qpos.copy(),
                d.mocap_pos.copy(),
                d.mocap_quat.copy(),
                sorted(w.occluded_rings()),
                w.frame_dropped(),
                self.targets_removed,
            )
        )
        self._cam_ready = False
        self._cam_next = max(self._cam_next + self.camera_period, now)

    # ------------------------------------------------------------------ main loop
    def run(self, duration: float | None = None) -> None:
        """Serve until :meth:`stop` (or ``duration`` s): the physics advances in real time,
        one 10 ms tick at a time (two 5 ms control steps)."""
        import sys

        sys.setswitchinterval(0.0005)  # the command subscribers get the interpreter between ticks
        w = self.world
        steps = max(1, int(round(READING_PERIOD / w.control_dt)))
        if self.camera_period > 0:
            self._start_camera()
        t_end = math.inf if duration is None else time.perf_counter() + duration
        next_tick = time.perf_counter()
        last_truth = -math.inf
        try:
            while not self._stop.is_set() and time.perf_counter() < t_end:
                with self._inbox_lock:
                    inbox, self._inbox = self._inbox, []
                for apply in inbox:
                    apply()
                for p in self.ports.values():
                    if p.busy and w.time >= p.homing_until:
                        p.busy, p.homed = False, True
                w.step(control_steps=steps)
                now = time.time()
                for p in self.ports.values():
                    self._publish_arm(p, now)
                if self.camera_period > 0:
                    self._camera_tick(now)
                if self._last_pub is not None and self.ticks >= 100:  # the first second sets up connections
                    self.max_gap = max(self.max_gap, now - self._last_pub)
                self._last_pub = now
                if now - last_truth >= 1.0:
                    self._publish_truth(now)
                    last_truth = now
                self.ticks += 1
                next_tick += READING_PERIOD
                delay = next_tick - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                else:
                    self.overruns += 1
                    if delay < -READING_PERIOD:  # far behind: do not burst to catch up
                        next_tick = time.perf_counter()
        finally:
            self._stop.set()
            self._publish_truth(time.time())
            if self.camera_period > 0:
                self._cam_conn.send(None)
                self._cam_proc.join(timeout=3.0)
                if self._cam_proc.is_alive():
                    self._cam_proc.terminate()

    def stop(self) -> None:
        self._stop.set()


__all__ = ["HOMING_S", "JOINT_NAMES", "NAMESPACES", "SimNode"]
