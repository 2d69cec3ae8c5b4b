r"""The multibody plant's drawing hook: its own SceneGraph geometry posed from a logged run, published
through Drake's ``MeshcatVisualizer`` (:func:`wl_drake.viz.record_body_replay` records it)::

    MultibodyWheelLoader --query--> MeshcatVisualizer (prefix "multibody") --> Meshcat (recording)

- the rear frame: the free body at [x_r, y_r] with yaw theta, at the rest height, pitch and roll
  of the payload on board (:func:`~wl_drake.plants.multibody.rest_pose`);
- the articulation joint at gamma;
- each wheel turned by its centre's logged travel over its loaded radius, so the wheels roll
  (inner and outer wheels apart);
- the payload (``/drake/multibody/chassis/payload``) shown while any of it is on board, hidden
  from the instant the dump has emptied the bucket (the plant's own schedule,
  ``payload_until_s`` = the end of the plan's first half, as the cycle builder sets it).

The plant's own 400 m ground is removed in favour of the site's. Scene tree::

    /drake/multibody/chassis/{rear_frame, front_frame, payload}/...   the bodies' visual geometry
    /drake/multibody/wheels/<wheel>_wheel/wheels/{tyre, spoke}         the wheels
    /drake/multibody_trace                                             the driven rear-axle path
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from wl_drake.model import axle_points
from wl_drake.plants.multibody.model import WHEEL_NAMES
from wl_drake.plants.multibody.params import MultibodyParams
from wl_drake.plants.multibody.rest import rest_pose
from wl_drake.plants.multibody.system import make_multibody_plant

PREFIX = "multibody"
"""The MeshcatVisualizer's prefix: the plant's geometry is under ``/drake/multibody``."""
PAYLOAD_PATH = f"/drake/{PREFIX}/chassis/payload"
TRACE_PATH = f"/drake/{PREFIX}_trace"
BODY_PATHS = tuple(f"/drake/{PREFIX}/chassis/{body}" for body in ("rear_frame", "front_frame", "payload")) + tuple(
    f"/drake/{PREFIX}/wheels/{wheel}_wheel" for wheel in WHEEL_NAMES
)
"""The scene paths of the multibody bodies (each holds its visual geometry)."""


class MultibodyReplay:
    """The multibody plant with a ``MeshcatVisualizer`` on its query port, posed from logged states
    (the replay hook of :class:`wl_drake.viz.BodyReplay`)."""

    trace_path = TRACE_PATH
    replaced_paths = (f"/drake/{PREFIX}/ground",)
    """The site's ground replaces the plant's 400 m slab."""

    def __init__(self, meshcat: Meshcat, vehicle, params: MultibodyParams, payload_until_s: float, *, seed: int = 0):
        builder = DiagramBuilder()
        self.loader = builder.AddSystem(
            make_multibody_plant(vehicle, params, payload_until_s=payload_until_s, seed=seed)
        )
        # Illustration geometry: what a viewer sees (the collision tyres are the same cylinders).
        self.visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            self.loader.GetOutputPort("query"),
            meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix=PREFIX, delete_on_initialization_event=False),
        )
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.model = self.loader.model
        self.plant_context = self.model.plant.GetMyMutableContextFromRoot(self.context)
        self.vehicle = vehicle
        self.params = self.loader.params
        full = self.params.bodies.payload_mass
        # One stiffness per payload state: the hydroelastic sinks are settled (0.2 s) per distinct mass.
        self._stiffness = {m: self.loader.axle_stiffness(m) for m in {0.0, full}}
        self._samples = (np.zeros(0), np.zeros((0, 4)), np.zeros((0, len(WHEEL_NAMES))))

    def wheel_angles(self, x: np.ndarray) -> np.ndarray:
        """Wheel angles (rad), (K, 4) in :data:`WHEEL_NAMES` order: each wheel centre's travel along
        its frame's heading over the loaded radius, from 0 at the first sample."""
        rear, _, front = axle_points(x, self.vehicle)
        half = self.params.wheels.track / 2.0
        radii = self.loader.statics(self.params.bodies.payload_mass)[1]
        angles = []
        for name in WHEEL_NAMES:
            centre, heading = (rear, x[:, 2]) if name.startswith("rear") else (front, x[:, 2] + x[:, 3])
            side = 1.0 if name.endswith("left") else -1.0
            points = centre + side * half * np.column_stack([-np.sin(heading), np.cos(heading)])
            mid = 0.5 * (heading[1:] + heading[:-1])
            along = np.sum(np.diff(points, axis=0) * np.column_stack([np.cos(mid), np.sin(mid)]), axis=1)
            radius = radii[0] if name.startswith("rear") else radii[1]
            angles.append(np.concatenate([[0.0], np.cumsum(along)]) / radius)
        return np.column_stack(angles)

    def pose(self, t: float, x, wheel_angles) -> None:
        """Set the plant's positions for the logged state ``x`` at time ``t`` (the payload as scheduled)."""
        self.context.SetTime(float(t))
        mass = self.loader.payload_on_board(float(t))
        x_r, y_r, theta, gamma = (float(c) for c in x)
        stiffness = self._stiffness[0.0 if mass == 0.0 else self.params.bodies.payload_mass]
        rest = rest_pose(self.params, self.vehicle, mass, gamma, stiffness)
        mbp, ctx = self.model.plant, self.plant_context
        mbp.SetFreeBodyPose(
            ctx,
            self.model.rear,
            RigidTransform(
                RollPitchYaw(rest.roll, rest.pitch, theta), [x_r, y_r, self.params.wheels.radius - rest.sink]
            ),
        )
        self.model.articulation.set_angle(ctx, gamma)
        for name, angle in zip(WHEEL_NAMES, wheel_angles):
            mbp.GetJointByName(f"{name}_axle").set_angle(ctx, float(angle))

    def publish(self) -> None:
        """Send the posed geometry (into the recording at the context's time, when recording)."""
        self.visualizer.ForcedPublish(self.visualizer.GetMyContextFromRoot(self.context))

    def emptied_at(self) -> float | None:
        """The first instant at which the bucket is empty (s), None if it never is."""
        changes = self.loader.payload_change_times()
        return next((t for t in changes if self.loader.payload_on_board(t) == 0.0), None)

    def set_samples(self, t: np.ndarray, x: np.ndarray) -> None:
        """The samples to be drawn, (K,) times and (K, 4) states: the wheel angles are integrated over them."""
        self._samples = (t, x, self.wheel_angles(x))

    def pose_sample(self, k: int) -> None:
        t, x, angles = self._samples
        self.pose(t[k], x[k], angles[k])

    def visibility(self, t_first: float, t_last: float) -> list[tuple[str, bool, float]]:
        """(path, visible, time): the payload shown from the first sample, hidden once the bucket is empty."""
        changes = [(PAYLOAD_PATH, True, float(t_first))]
        emptied = self.emptied_at()
        if emptied is not None and emptied <= t_last:
            changes.append((PAYLOAD_PATH, False, emptied))
        return changes
