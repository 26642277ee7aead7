# autograsp parameters. Each stage in dvc.yaml lists exactly the keys it reads.
seed: 0
workers: 2             # worker processes of simulate, masks, grasps and augment (outputs do not depend on it)

sim:
  out_dir: data/raw
  train_sequences: 8
  test_sequences: 9     # another camera position, no faults: 9 piles give about 88 labelled test frames
  pile: scatter        # scatter: logs_min..logs_max logs over spread_m | heap: 16-24 logs, most on another (sim.heap)
  objects: logs        # logs | mixed: boxes, cylinders standing and lying, bowls and cups, and logs (sim.mixed)
  logs_min: 9          # logs per pile (uniform integer range)
  logs_max: 12
  radius_m:
  - 0.025
  - 0.042
  length_m:
  - 0.22
  - 0.40
  taper: 0.15          # largest relative loss of radius from one end of a log to the other
  spread_m: 0.11       # half-width of the square the logs are dropped into
  depth_scale_m: 0.001
  train_eye:                      # camera position (m), looking at the origin
  - 0.0
  - -0.30
  - 0.95
  test_eye:                       # the test split: another camera position, as in the seed
  - 0.28
  - 0.20
  - 0.88
  jaw_width_m: 0.04     # w of the manual (truth) labels, as grasps.jaw_width_m
  manual_open_factor: 1.3   # h of the manual labels = true apparent diameter x this (as 1 + grasps.open_margin)
  manual_logs: next    # the simulated person labels, in each train frame: next (the log taken next) | free (every
                       #   visible free log, as an annotator marking all graspable logs); test: always next
  sensor: d435         # d435 (active stereo) | tof (Kinect v2-like) | normalised8 (d435 shipped as 8-bit depth) | ideal
  noise_sigma0_m: 0.0012          # ideal: sigma(z) = sigma0 + k (z - 0.4)^2
  noise_k_per_m: 0.0019
  random_dropout: 0.003           # ideal: share of readings lost anywhere
  d435:                # sim/sensor.py apply_d435: numbers and sources
    subpixel_px: 0.08       # RMS disparity error; sigma(z) = z^2 subpixel / (fx baseline)
    baseline_m: 0.050       # also sets the occlusion band left of near objects: fx B (1/z_near - 1/z_far) px
    edge_jump_m: 0.01       # a 3x3 depth range above this is a depth edge
    flying_share: 0.3       # edge pixels that mix foreground and background depth
    edge_dropout: 0.25      # per-frame holes within edge_band_px of an edge (they flicker)
    edge_band_px: 2
    lowtex_dropout: 0.01    # per-frame holes where the 5x5 grey std is below lowtex_std
    lowtex_std: 2.0
    random_dropout: 0.002
    min_range_m: 0.28       # nearer: no reading (D435 datasheet Min-Z at 1280x720)
  tof:                 # sim/sensor.py apply_tof: sigma = (sigma0 + sigma2 z^2) / sqrt(albedo / 0.5)
    sigma0_m: 0.0013
    sigma2_per_m: 0.0003
    edge_jump_m: 0.01
    flying_share: 0.6       # mixed pixels on depth edges
    multipath_px: 2         # edge zone blurred by multipath
    dark_albedo: 0.12       # mean RGB / 255 below which readings drop out ...
    dark_dropout: 0.6       # ... up to this probability at black
    random_dropout: 0.001
    min_range_m: 0.5        # nearer: no reading (Kinect v2)
  normalised8:         # camera.json depth_encoding linear8: value v -> depth_min_m + v (max - min) / 255, 0 = none
    depth_min_m: 0.5
    depth_max_m: 1.8        # 5.1 mm per step
  rgb_drift:           # per-frame colour drift of every sensor but ideal
    exposure_sigma: 0.015
    white_balance_sigma: 0.008
  mixed:               # sim.objects mixed (a scatter pile): kinds drawn by share, sizes a 85 mm gripper can take
    objects_min: 8
    objects_max: 11
    share_box: 0.35
    share_cylinder: 0.25
    share_bowl: 0.15
    share_log: 0.25
    box_narrow_m:           # the side a gripper closes across
    - 0.03
    - 0.06
    box_long_m:
    - 0.07
    - 0.16
    box_height_m:           # flat parts at the low end, parcels at the top
    - 0.015
    - 0.07
    cylinder_radius_m:
    - 0.015
    - 0.03
    cylinder_length_m:
    - 0.06
    - 0.16
    upright_share: 0.4      # cylinders standing on an end
    bowl_rim_radius_m:
    - 0.035
    - 0.065
    bowl_height_m:          # a cup when taller than its rim is wide
    - 0.03
    - 0.09
    bowl_flare:             # bottom radius / rim radius
    - 0.65
    - 0.95
    wall_m:
    - 0.004
    - 0.007
  domain:              # domain randomisation for real cameras (sim/domain.py): a look drawn per pile
    randomise: false   # true: per pile the camera, the support's and objects' colours, the light, a tray
    height_m:          # the camera's height above the support
    - 0.45
    - 1.0
    tilt_deg:          # its optical axis from the vertical, any azimuth
    - 0.0
    - 35.0
    target_jitter_m: 0.05
    fx_scale:          # focal length x this
    - 0.85
    - 1.15
    plain_ground_share: 0.6   # a plain support of any hue (painted, a plastic bin) instead of the soil
    ground_saturation:
    - 0.05
    - 0.85
    ground_value:
    - 0.25
    - 0.9
    any_colour_share: 0.6     # objects other than logs of any hue instead of their kind's palette
    ambient:           # light coefficients (the fixed look: 0.45, 0.6, gain 1.25)
    - 0.3
    - 0.6
    diffuse:
    - 0.4
    - 0.8
    gain:
    - 0.8
    - 1.25
    tray_share: 0.5    # piles set in a tray: four static walls around the drop square
    tray_margin_m:     # wall distance beyond sim.spread_m
    - 0.14
    - 0.24
    tray_height_m:
    - 0.05
    - 0.15
    sensors: []        # each pile's sensor profile drawn from these, e.g. [d435, tof] (empty: sim.sensor)
    surround_share: 0.0  # piles with raised surroundings: static blocks of any hue beyond the tray's place (the
                         #   next bin, a shelf, a book: a real bin's surroundings rise far above its floor); 0: none
    surround_blocks:     # how many (at most 12)
    - 3
    - 8
    surround_size_m:     # each side of a block's top
    - 0.06
    - 0.3
    surround_height_m:
    - 0.05
    - 0.3
    surround_reach_m:    # a block's near side beyond the tray's walls (their place where the pile has no tray)
    - 0.0
    - 0.3
  faults:              # per-step probabilities, train split only (the test split has none)
    two_removed: 0.05
    nothing_removed: 0.05
    camera_bumped: 0.05
  heap:                # sim.pile: heap, like the seed's Figure 2: most logs lie on another (sim/scene.py LogPile)
    logs_min: 16            # logs per heap (uniform integer range)
    logs_max: 24
    spread_m: 0.2           # half-width of the square the spots' centres are drawn in (m) ...
    reach_m: 0.3            # ... spots with an end farther out (m) last: 0.3 m keeps logs in both eyes' views
    tries: 50               # random spots drawn per log
    trials: 6               # the lowest of them on other logs are test-dropped (0.5 s; and one on the ground):
                            #   the log takes the lowest where nothing rolls, so the heap does not collapse
    lift_m: 0.05            # a place on another log counts this much lower (m): the heap grows up, not only out
    min_resting_share: 0.6  # a heap with fewer of its logs on another collapsed while built: built again ...
    attempts: 3             # ... up to this many times in all, from the same logs (the best is kept)

ingest:
  raw_dir: data/raw

diff:
  method: adaptive     # adaptive | metric | paper
  # adaptive: a pixel changed when |after - before| > k * sigma_diff(z) + quantum, with the sensor's noise
  #   sigma(z) and depth quantum measured on each pair's static part (one set of params for every sensor)
  k: 4.0
  # metric: depth grew by more than  min_m + a z^2 + b z + c  (z in m)
  min_m: 0.004
  a: 0.004
  b: 0.0
  c: 0.0
  # paper (the seed's): both depth images normalised to 0-255, |I1 - I2| > paper_threshold
  paper_threshold: 8

refine:
  open_px: 5           # elliptical kernel sizes (px) of the binary opening and closing: per-pixel speckle
  close_px: 7
  sigma: 1.0           # Gaussian after the morphology, px (the seed: 1)
  large_component_cm2: 36.0  # another component of at least this area (cm^2 at its depth) is a second object ...
  settle_depth_ratio: 0.4    # ... unless its median depth change is below this x the kept one's and its median
  settle_rgb_ratio: 0.5      #   colour change below this x the kept one's: a neighbour that settled (still there,
                             #   a little lower), not a second removal (label/pair.py settled_components); 0: off
  join_unread: true          # pieces of the change joined only through pixels without a reading before the removal
                             #   and with one after it (a top nearer than the sensor's minimum range) are one object;
                             #   two objects taken at once never are (the table between them reads in both frames).
                             #   false: each piece its own (a box top too near: multiple_objects; docs/results.md)
  moved_max_m: 0.04          # another large component whose before-surface the after frame shows again, moved by
  moved_match: 0.5           #   at most moved_max_m (m, in the image and in depth), on moved_match of its pixels (to
                             #   1 cm) and partly where the frame changed, is a neighbour that rolled or slid, not a
                             #   second removal (label/pair.py moved_away); 0: off. Keep it below the thinnest
                             #   object's thickness: a thinner one taken could be 'found' on what lay under it
  shrunk_min_width_m: 0.01   # qa.max_shrunk_cm2 counts only depth that came closer over at least this width (m):
                             #   not the sliver along a neighbour that slid a few mm; 0: every shrunk pixel (heaps,
                             #   tof: false rejects 2 of 86 -> 0, every other profile and pile as before)

grasps:
  per_object: 10
  spread: 0.2          # std of centre positions along the spine, as a share of its length
  end_margin: 0.1      # share of the spine kept free of centres at each end
  open_margin: 0.3     # h = chord across the mask x (1 + open_margin): the gripper's clearance
  jaw_width_m: 0.04    # w: jaw extent in metres, converted with local depth and fx
  jaw_width_px: 12     # w when a recording has no intrinsics
  skeleton_scale: 0.5  # thin the mask crop at this scale (1 = full resolution; the line barely moves)
  propagate: true      # also label earlier frames where the removed log was provably free (depth unchanged on it)
  propagate_margin_m: 0.013   # guard band around its mask that must stay unchanged too, m at its depth (8 px here)
  propagate_noise_px: 4    # opening (px) dropping sensor noise from each pair's depth change (diff threshold)
  propagate_bumps: true    # also across a camera bump, by the pair's registered motion (label/propagate.py)
  propagate_guard: beside  # any: any change on the guard band stops it | beside: not a neighbour taken away beside the log ...
  propagate_above_m: 0.005 # ... i.e. one that lay no higher than the log's adjacent surface + this (m): it did not rest on it
  border: fill         # a chord that runs off the frame measures only the visible part of the object:
                       #   fill: the median of the spine's whole chords (none: no rectangle there) | drop | keep (the seed's)
  hollow: rim          # a mask with an enclosed hole (a bowl or cup taken from above): rim grasps | off (spine ones)
  ablate: none         # none | axis | opening | centres | qa: swap that part of the auto labels for the truth (simulation only)

qa:                   # each threshold: its name, its unit, why
  objects: any                # any | logs: logs also applies the priors of a pile of logs: not_elongated and
                              #   opening_outlier (any: a recording of different things, a box, a bowl, a bottle)
  min_area_cm2: 10.0          # mask below this (cm^2 at its depth): nothing was removed
  max_area_cm2: 2500.0        # mask above this: not one object (a pile collapse, a lighting change)
  max_large_components: 1     # more large components than this: two objects taken
  min_largest_share: 0.75     # the largest component holds at least this share of the change, else two objects
  max_motion_px: 0.7          # camera motion found by registration above this (px), uncorrected: camera moved
  max_motion_fit_px: 3.5      # registration's fit above this (px) even unverified by the depth: camera moved (a still
                              #   camera's fit stays below 2.8 px on every profile and under the pair's own noise, bumps
                              #   give 4.4 px and up; the depth's verdict on a bump flips with its noise: bench/qa_stability.py)
  max_outside_change: 0.1     # share of the valid frame away from the mask that changed: the scene was disturbed
  max_shrunk_cm2: 30.0        # area that came closer beyond the noise (cm^2): something added or moved
  min_spine_cm: 3.0           # spine shorter than this: no line to grasp along
  min_elongation: 1.3         # qa.objects=logs only: spine length / median opening below this
  max_opening_dev: 0.6        # qa.objects=logs only: |h_pair / h_others - 1| above this is an outlier; h_others: the
                              #   median opening of the sequence's other pairs with grasps of the pair's kind (rim or
                              #   across), compared only with 3 or more of them (qa.py MIN_OTHER_PAIRS)
  bad_iou: 0.7                # scoring only: a no-fault pair whose mask IoU is below this is bad anyway

validity:              # a valid grasp (judged with simulation truth), for the qa stage's label metrics and evaluate
  max_angle_deg: 20    # closing axis within this of the log's normal
  min_open: 0.9        # opening h between these multiples of the log's apparent diameter
  max_open: 1.8

augment:
  factor: 100
  size: 227
  crop_px: 480         # side of the square cut from the frame before resizing
  max_shift_px: 60
  shard_size: 1000
  with_depth: true     # also warp the depth frames (needed for model.input: rgd)
  workspace_share: 0.0 # share of train views blanked (black, no depth) outside a random box that holds their labels'
                       #   centres: what the network sees with evaluate.workspace: support (a bin's floor box, black
                       #   beyond); each side drawn between the labels and the view's edge (augment.py workspace_box)
  zoom:                # train views cut as crop_px x a factor drawn log-uniformly in [min, max]: below 1 objects larger
  - 1.0                #   than crop_px shows them (the scales a pyramid's finer looks need, trained; tools/train_scales.py
  - 1.0                #   prints a run's range); [1, 1]: crop_px only (no draw: the views of before)
  cleared_views: 0     # views of each train sequence's cleared frame (its last, the pile gone), trained as background
                       #   (no grasp: the bare bin, walls, support); 0: none. Only for recordings that clear the pile

model:
  family: frcnn        # frcnn (Faster R-CNN, Chu et al.) | grconv (pixel-wise maps, GR-ConvNet style; model/grconv.py)
  backbone: resnet18   # resnet18 | resnet50
  backbone_weights: ''  # local ImageNet weights file; empty: torchvision cache, else random init
  angle_bins: 19
  input: rgd           # rgd (the seed's: blue replaced by depth) | rgb | rgh: blue = height above the support plane
                       #   (autograsp/scene/height.py: the same for any camera height and tilt; augment writes it)
  anchors: fitted      # fitted: sizes and ratios = percentiles 10/50/90 of the training boxes' sqrt(w h) and w / h
                       #   (model/anchors.py; logged by train, kept in the checkpoint) | fixed: the two lists below
  anchor_sizes:        # fixed: Chu et al.'s
  - 8
  - 16
  - 24
  - 28
  aspect_ratios:
  - 0.5
  - 1.0
  - 2.0
  rpn_pre_nms_train: 300   # proposal counts, RoI batch and sampling dominate a CPU step (bench/model.py)
  rpn_post_nms_train: 150
  rpn_pre_nms_test: 300
  rpn_post_nms_test: 50    # 150 -> 50: 96.5 % against 96.4 % valid at seed 0, ONNX view 77 -> 53 ms (docs/results.md)
  roi_batch: 64
  roi_sampling: 1
  head_width: 256
  grconv_width: 16     # grconv: channels of its first layer (GR-ConvNet: 32; bench/model.py)
  grconv_blocks: 5     # grconv: residual blocks at 1/8 of the input (3: 77.2 %, 5: 83.8 % valid at seed 0, docs/results.md)

train:
  profile: cpu          # cpu | paper: the keys listed in profiles.<name> override model.* and train.*
  labels: auto          # auto | manual
  iterations: 1500
  batch_size: 4
  lr: 0.0003            # Adam; the seed's 1e-4 constant (profile paper) trains slower from random init
  schedule: cosine      # constant | cosine (decay to 0 over the iterations): +5.7 points valid rate here
  warmup_steps: 100     # linear learning-rate warm-up
  device: auto          # auto | cpu | cuda
  checkpoint_every: 250
  threads: 2
  seed: 0               # added to `seed` for the training run only (init, sampling, order): -S train.seed=1 repeats it
  data: memory          # memory | stream (the shards read one row group at a time through a shuffle buffer: another order)
  shuffle_buffer: 1000  # stream: images held for shuffling
  loader_workers: 0     # DataLoader worker processes decoding the PNGs (0: the training process)
  processes: 1          # > 1: the stage restarts itself under torchrun with that many processes (one per GPU; batch_size is the global batch)

profiles:
  cpu: {}     # model.* and train.* as written above: about 26 minutes of training on 2 quiet CPU cores
  paper:      # the seed's: ResNet-50, 50000 iterations, for a GPU
    backbone: resnet50
    iterations: 50000
    batch_size: 8
    device: cuda
    roi_batch: 128
    roi_sampling: 2
    rpn_pre_nms_train: 600
    rpn_post_nms_train: 300
    lr: 0.0001          # the seed's Adam learning rate, constant
    schedule: constant
    warmup_steps: 0

finetune:              # the seed's proposal: pre-train on the auto labels, fine-tune on N manually labelled frames
  frames: 0            # train frames with manual labels (a seeded draw, 5 within 10 within 20): 0 = none, -1 = all
  iterations: 300      # steps on their augmented images, from models/detector.pt (about 2 min on 2 CPU cores)
  lr: 0.0001           # Adam
  schedule: cosine     # constant | cosine
  warmup_steps: 0

inference:             # how the detector runs on a frame: stamped into models/final.pt by finetune (and into the ONNX
                       #   file by `autograsp export model`); evaluate, the trials and `autograsp predict` run the
                       #   model with it (an argument or flag overrides one; `autograsp predict --show-settings`)
  view: frame          # frame: each whole frame in tiles at the trained metric scale, as a robot runs it
                       #   | centre: the augment.crop_px square at its centre only
  view_scales:         # view frame: the frame looked at with views at each of these multiples of the trained metres per
  - 1.0                #   view pixel, candidates merged by NMS; e.g. [1.0, 0.6]: also a finer look, as the training's nearer
                       #   cameras saw (tools/train_scales.py prints a run's training range; docs/results.md)
  covered_rise_m: 0.015  # drop a candidate when, along its object from the grasp centre, the depth comes this much
                       #   nearer before the object ends: something lies on it (src/autograsp/scene/covered.py; view frame;
                       #   bench/covered.py on every profile: 1 cm drops 23 % of free-log grasps on 8-bit depth); 0: off
  covered_scan_m: 0.5  # how far along the object the scan looks, m (the longest object)
  covered_end: fall    # fall: the object ends where the depth falls back 3 cm | support: also where its height above the
                       #   frame's support plane drops below half the centre's (a thin object's end: its scan no longer
                       #   runs on over the support to the next object; covered.py)
  workspace: frame     # frame: grasps sought over the whole frame | support: over the support's footprint only (the
                       #   fitted plane's readings, filled hull: a bin's floor, a table top; src/autograsp/scene/workspace.py),
                       #   in tiles over its bounding box at the scale of its median depth: none on a bin's rim or beside it
  score_threshold: 0.3 # grasps at or above this score (evaluate's metrics at this threshold; its curve at others)
  nms_iou: 0.3         # rotated NMS: a candidate overlapping a better one by more than this IoU is dropped
  top_k: 10            # at most this many grasps a frame, best first

evaluate:              # detection metrics on the test split; how the detector runs is the model's inference block
  rect_iou: 0.25
  rect_angle_deg: 30
  bootstrap: 1000      # resamples of the test images for the 95 % intervals in metrics.json (seeded by seed)
  free_rects_per_log: 5    # true rectangles per free log for rect_*_free (as the simulated manual labels)

trials:                # simulated grasp trials on test scenes rebuilt from the truth (src/autograsp/trials.py)
  max_frames: 1000     # test frames tried (one trial each of detector, oracle, naive), at most: every labelled one
  clearing_piles: 100  # test piles cleared from frame 0 (at most: every one): pick -> re-render -> predict -> pick
  clear_naive: true    # the naive baseline clears them too (the oracle has no labels after a pick)
  max_failures: 3      # a clearing run stops after this many failed picks in a row
  max_picks_per_log: 1.5   # ... or after ceil(this x logs) picks
  score_threshold: 0.0 # detector: its top-1 candidate at or above this score (the rest: the model's inference)
  naive_window_px: 20  # naive: neighbourhood radius of the highest point
  naive_band_m: 0.01   # naive: its region = connected pixels within this below the highest point
  naive_open_frac: 0.9 # naive: opening = this x gripper.max_opening_m
  figure_trials: 4     # detector trials shown in reports/figures/trials.png
  threads: 2           # torch CPU threads (of each clearing worker too)
  workers: 2           # processes for the trials' physics and the clearing runs (the outcomes do not depend on it)
  gripper:             # a Robotiq 2F-85-sized parallel-jaw hand on an arm (sim/gripper.py)
    finger_length_m: 0.06
    finger_width_m: 0.022      # pad extent: the jaw extent w
    finger_thickness_m: 0.01
    max_opening_m: 0.085       # stroke
    force_n: 40.0              # per finger
    lift_m: 0.15
    hold_s: 1.0
    approach_clearance_m: 0.08
    depth_frac: 0.25           # fingertips stop this x opening beyond the grasp centre
    approach_speed_m_s: 0.1
    lift_speed_m_s: 0.1
    close_speed_m_s: 0.05
    finger_friction: 1.0
    palm_height_m: 0.02
    arm_force_n: 500.0
    success_rise_frac: 0.5     # lifted = rose by at least this x lift_m at the end of the hold
    disturb_m: 0.02            # another log that moved farther is disturbed
    max_steps: 3000            # per trial (1/240 s steps); beyond: failure "timeout"
    stop_force_n: 150.0        # guarded descent stops above this contact force (UR e-Series protective stop)
    centre_depth_frac: 0.5     # grasp centre = visible surface point + this x opening along the camera ray
