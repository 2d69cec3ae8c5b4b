# Quarry site: the second shipped layout (load with `--scenario quarry` or
# `shipped_scenarios()["quarry"]`).
#
# Compared with the default site the whole working area is rotated by 0.35 rad (~20 deg)
# and mirrored: the machine still faces the pile at the loading pose, but the truck
# stands on its right-hand side (-y in the machine's frame), so the Y-shaped cycle turns
# the other way. The pile is larger and further from the loading pose, the truck is
# longer and wider, and a rock lies behind the cusp of the reversing leg, clear of the
# natural Y path (the planned axle points pass it at ~2.7 m).
#
# Poses are rear-axle states [x_r (m), y_r (m), theta (rad), gamma (rad)]; obstacles are
# rectangles with centre (m), size [length along yaw, width] (m) and yaw (rad).
name: quarry

vehicle:            # the paper's machine (Table 1); optional limits take their defaults
  L_f: 1.6          # joint -> front axle (m)
  L_r: 1.6          # rear axle -> joint (m)
  v_max: 2.5        # m/s
  gdot_max: 0.25    # rad/s
  gamma_max: 0.4    # rad; min rear-axle turning radius ~7.9 m

# At the pile face, square to it (theta = pile yaw). Front axle at (13.01, 6.10),
# 1.15 m from the pile face. By the machine's outline (wl_drake/model/outline.py): the
# bucket 1.05 m into the pile, the front frame 0.85 m from it, the rear frame 2.75 m.
loading_pose: [10.0, 5.0, 0.35, 0.0]

# Facing the truck's side square on (theta = truck yaw - pi/2): rear axle 7.6 m to
# the right of and 3.7 m ahead of the loading pose in its frame (heading change -90
# deg). By the outline: the bucket 1.00 m over the truck's side, the front frame
# 0.90 m from the truck, the rear frame 3.20 m from the pile (the sites'
# outline_safety_distance is 0.5 m). Until issue 25 the pose was 2.6 m nearer the
# pile, [15.7, 0.16] (its bucket ended 0.10 m short of the truck's side), and the
# truck 1.5 m nearer too: from there the frames could not leave the pose at 0.5 m
# (pile behind, truck ahead; docs/planner.md), so pose and truck moved 1.5 m
# along the machine's heading.
unloading_pose: [16.594, -2.279, -1.2207963267948966, 0.0]

obstacles:
  - name: pile      # gravel pile, its 10 m face towards the loading pose
    center: [16.03, 7.73]
    size: [4.5, 10.0]
    yaw: 0.35
    bucket_may_enter: true   # the bucket fills here (the frames never enter)
  - name: truck     # dump truck, long side towards the unloading pose
    center: [18.584, -7.729]
    size: [10.0, 2.8]
    yaw: 0.35
    bucket_may_enter: true   # the bucket dumps over the bed
  - name: rock      # boulder ~4 m behind where the machine stops reversing
    center: [2.57, 4.95]
    size: [1.5, 1.2]
    yaw: 0.85

safety_distance: 1.0  # m, for rear axle, joint and front axle (the paper's point model)
# outline_safety_distance (optional, 0.5 m): for the frames of the machine's outline

planner:
  N: 100            # steps per half
  Ts: 0.2           # s; each half lasts N Ts = 20 s

work_cycle:         # the cycle's phases (wl-drake operate): the pile's material and the truck's side
  material: blasted_rock   # the fill model (wl_drake/model/work_cycle.py: MATERIALS)
  truck_side_height: 2.5   # m; the bucket's lip clears it by 0.3 m to dump

truck_placement:    # where a working shift (wl-drake operate) draws the truck's centre, per cycle
  region: [13.6, 16.6, -14.5, -11.5]   # [x0, x1, y0, y1] (m): the trucks of docs/operation.md's shifts
  yaw_range: 0.5                       # rad about the truck's yaw above
