schema: '2.0'
stages:
  simulate:
    cmd: python stages/simulate.py
    deps:
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/domain.py
      hash: md5
      md5: f3c4b08ffb0dc4737d8d96b75e0501f3
      size: 5123
    - path: src/autograsp/config/heap.py
      hash: md5
      md5: a4f14f9aefe4024a1b443d4d91ef95a2
      size: 2154
    - path: src/autograsp/config/mixed.py
      hash: md5
      md5: 673ee9f7f10ec3036064f278248f69e1
      size: 2421
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/config/sensor.py
      hash: md5
      md5: 58c31d3e54a9facf15dfac4e7d8f8f90
      size: 4636
    - path: src/autograsp/config/sim.py
      hash: md5
      md5: 922683540b52b9c21adfaeea8f404fec
      size: 2770
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/reference.py
      hash: md5
      md5: 48378b36845c98b22a6215228bce4249
      size: 7410
    - path: src/autograsp/seeding.py
      hash: md5
      md5: c22d290daa661b54c818608dab8c0868
      size: 467
    - path: src/autograsp/shapes.py
      hash: md5
      md5: f9c71ef2fefbf42c2a9230c4cfcd7345
      size: 27552
    - path: src/autograsp/sim/__init__.py
      hash: md5
      md5: c8c77d619885d25bebcd50febb540edb
      size: 211
    - path: src/autograsp/sim/camera.py
      hash: md5
      md5: 1eb384a1f0045134e40adb8f93d0bc72
      size: 2897
    - path: src/autograsp/sim/domain.py
      hash: md5
      md5: 9092331ef9e3003270c4da85077b4c40
      size: 8505
    - path: src/autograsp/sim/pipeline.py
      hash: md5
      md5: d4fb32bc29f1e05fc418786f135f0840
      size: 3531
    - path: src/autograsp/sim/record.py
      hash: md5
      md5: e06d48ee19da6b39c7bdb715700812ad
      size: 22503
    - path: src/autograsp/sim/scene.py
      hash: md5
      md5: f23dae973d19a2fc46591d1dae76d2a1
      size: 28013
    - path: src/autograsp/sim/sensor.py
      hash: md5
      md5: 3990439af581d306deddb41b7da0a491
      size: 15867
    - path: src/autograsp/sim/texture.py
      hash: md5
      md5: 14086869561911abdf3314a135ae6927
      size: 4626
    - path: src/autograsp/viz.py
      hash: md5
      md5: 326de42a3af57d319a4716df99d024c2
      size: 6887
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/simulate.py
      hash: md5
      md5: 927a7cd605d7e6e89ac305c71a3a1803
      size: 621
    params:
      params.yaml:
        seed: 0
        sim:
          out_dir: data/raw
          train_sequences: 8
          test_sequences: 9
          pile: scatter
          objects: mixed
          logs_min: 9
          logs_max: 12
          radius_m:
          - 0.025
          - 0.042
          length_m:
          - 0.22
          - 0.4
          taper: 0.15
          spread_m: 0.11
          depth_scale_m: 0.001
          train_eye:
          - 0.0
          - -0.3
          - 0.95
          test_eye:
          - 0.28
          - 0.2
          - 0.88
          jaw_width_m: 0.04
          manual_open_factor: 1.3
          manual_logs: next
          sensor: d435
          noise_sigma0_m: 0.0012
          noise_k_per_m: 0.0019
          random_dropout: 0.003
          d435:
            subpixel_px: 0.08
            baseline_m: 0.05
            edge_jump_m: 0.01
            flying_share: 0.3
            edge_dropout: 0.25
            edge_band_px: 2
            lowtex_dropout: 0.01
            lowtex_std: 2.0
            random_dropout: 0.002
            min_range_m: 0.28
          tof:
            sigma0_m: 0.0013
            sigma2_per_m: 0.0003
            edge_jump_m: 0.01
            flying_share: 0.6
            multipath_px: 2
            dark_albedo: 0.12
            dark_dropout: 0.6
            random_dropout: 0.001
            min_range_m: 0.5
          normalised8:
            depth_min_m: 0.5
            depth_max_m: 1.8
          rgb_drift:
            exposure_sigma: 0.015
            white_balance_sigma: 0.008
          mixed:
            objects_min: 8
            objects_max: 11
            share_box: 0.35
            share_cylinder: 0.25
            share_bowl: 0.15
            share_log: 0.25
            share_blob: 0.0
            box_narrow_m:
            - 0.02
            - 0.06
            box_long_m:
            - 0.07
            - 0.16
            box_height_m:
            - 0.01
            - 0.07
            cylinder_radius_m:
            - 0.01
            - 0.03
            cylinder_length_m:
            - 0.06
            - 0.16
            upright_share: 0.4
            bowl_rim_radius_m:
            - 0.035
            - 0.065
            bowl_height_m:
            - 0.03
            - 0.09
            bowl_flare:
            - 0.65
            - 0.95
            wall_m:
            - 0.004
            - 0.007
            blob_long_m:
            - 0.06
            - 0.14
            blob_narrow_max_m: 0.065
          domain:
            randomise: true
            splits: train
            height_m:
            - 0.45
            - 1.0
            tilt_deg:
            - 0
            - 50
            target_jitter_m: 0.05
            fx_scale:
            - 0.85
            - 1.15
            plain_ground_share: 0.6
            ground_saturation:
            - 0.05
            - 0.85
            ground_value:
            - 0.25
            - 0.9
            any_colour_share: 0.6
            ambient:
            - 0.3
            - 0.6
            diffuse:
            - 0.4
            - 0.8
            gain:
            - 0.8
            - 1.25
            tray_share: 0.5
            tray_margin_m:
            - 0.14
            - 0.24
            tray_height_m:
            - 0.05
            - 0.15
            tray_slope_deg:
            - 0.0
            - 0.0
            sensors:
            - d435
            - tof
            surround_share: 0.7
            surround_blocks:
            - 3
            - 8
            surround_size_m:
            - 0.06
            - 0.3
            surround_height_m:
            - 0.05
            - 0.3
            surround_reach_m:
            - 0.0
            - 0.3
          faults:
            two_removed: 0.05
            nothing_removed: 0.05
            camera_bumped: 0.05
          heap:
            logs_min: 16
            logs_max: 24
            spread_m: 0.2
            reach_m: 0.3
            tries: 50
            trials: 6
            lift_m: 0.05
            min_resting_share: 0.6
            attempts: 3
        workers: 2
    outs:
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: reports/sim/preview.png
      hash: md5
      md5: 53989ac03c83684d28fe437de7d12768
      size: 511710
  ingest:
    cmd: python stages/ingest.py
    deps:
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/ingest.py
      hash: md5
      md5: fa6d90e13d3cd48079670224e2228ce8
      size: 328
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/ingest.py
      hash: md5
      md5: 5761e15dd985b9d57515cf25b03caac9
      size: 1530
    params:
      params.yaml:
        ingest.raw_dir: data/raw
    outs:
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/manual.parquet
      hash: md5
      md5: 1c338942bb8afaf1a078ad49df1ed24f
      size: 35822
    - path: reports/ingest.json
      hash: md5
      md5: 5fdce0ff4aa384fac5cb704ba0d32f8f
      size: 243
  masks:
    cmd: python stages/masks.py
    deps:
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/label.py
      hash: md5
      md5: c7e906ea51a67472df7614944788c7ae
      size: 6564
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/label
      hash: md5
      md5: f1450e464e233c6d1a0e3909c0191533.dir
      size: 192090
      nfiles: 16
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/masks.py
      hash: md5
      md5: e63e790eeea3be3843150b735d4af3f4
      size: 1053
    params:
      params.yaml:
        diff:
          method: adaptive
          k: 4.0
          min_m: 0.004
          a: 0.004
          b: 0.0
          c: 0.0
          paper_threshold: 8
        motion:
          correct: false
          max_correct_px: 15.0
        refine:
          open_px: 5
          close_px: 7
          sigma: 1.0
          large_component_cm2: 36.0
          settle_depth_ratio: 0.4
          settle_rgb_ratio: 0.5
          join_unread: false
          objects_per_pair: 1
          moved_max_m: 0.04
          moved_match: 0.5
          shrunk_min_width_m: 0.01
        workers: 2
    outs:
    - path: data/masks
      hash: md5
      md5: 3fec345b29842ca211ac90c53abf3f30.dir
      size: 1100328
      nfiles: 316
    - path: data/pairs.parquet
      hash: md5
      md5: ed2ef431b531e4304fc95623b1913227
      size: 39673
  grasps:
    cmd: python stages/grasps.py
    deps:
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/masks
      hash: md5
      md5: 3fec345b29842ca211ac90c53abf3f30.dir
      size: 1100328
      nfiles: 316
    - path: data/pairs.parquet
      hash: md5
      md5: ed2ef431b531e4304fc95623b1913227
      size: 39673
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/label.py
      hash: md5
      md5: c7e906ea51a67472df7614944788c7ae
      size: 6564
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/label
      hash: md5
      md5: f1450e464e233c6d1a0e3909c0191533.dir
      size: 192090
      nfiles: 16
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/grasps.py
      hash: md5
      md5: 8e6e03764a90312afe9e8906d07dec83
      size: 1689
    params:
      params.yaml:
        diff:
          method: adaptive
          k: 4.0
          min_m: 0.004
          a: 0.004
          b: 0.0
          c: 0.0
          paper_threshold: 8
        grasps:
          per_object: 10
          spread: 0.2
          end_margin: 0.1
          open_margin: 0.3
          jaw_width_m: 0.04
          jaw_width_px: 12
          skeleton_scale: 0.5
          propagate: true
          propagate_margin_m: 0.013
          propagate_noise_px: 4
          propagate_bumps: true
          propagate_guard: beside
          propagate_above_m: 0.005
          propagate_inside_m: 0.0
          propagate_band_above_m: 0.02
          propagate_clear_m: 0.08
          opening: chord
          border: fill
          hollow: rim
          antipodal: none
          ablate: none
        workers: 2
    outs:
    - path: data/grasps.parquet
      hash: md5
      md5: 92f37679c7ed0107ad1e420890991d10
      size: 52886
    - path: data/spines.parquet
      hash: md5
      md5: 278e3be18c9d4de46a4b12b7fa94d096
      size: 17999
  qa:
    cmd: python stages/qa.py
    deps:
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/grasps.parquet
      hash: md5
      md5: 92f37679c7ed0107ad1e420890991d10
      size: 52886
    - path: data/manual.parquet
      hash: md5
      md5: 1c338942bb8afaf1a078ad49df1ed24f
      size: 35822
    - path: data/masks
      hash: md5
      md5: 3fec345b29842ca211ac90c53abf3f30.dir
      size: 1100328
      nfiles: 316
    - path: data/pairs.parquet
      hash: md5
      md5: ed2ef431b531e4304fc95623b1913227
      size: 39673
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: data/spines.parquet
      hash: md5
      md5: 278e3be18c9d4de46a4b12b7fa94d096
      size: 17999
    - path: qa/rejects.csv
      hash: md5
      md5: ca90fd5c83e3a3de8ee34eeb6f5e082c
      size: 15
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/label.py
      hash: md5
      md5: c7e906ea51a67472df7614944788c7ae
      size: 6564
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/config/qa.py
      hash: md5
      md5: 303a1cfdac2f30bdd16c9382a8359416
      size: 982
    - path: src/autograsp/config/validity.py
      hash: md5
      md5: a0f7d8b660d68ba9f42aab65bdca8355
      size: 487
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/label
      hash: md5
      md5: f1450e464e233c6d1a0e3909c0191533.dir
      size: 192090
      nfiles: 16
    - path: src/autograsp/label_figures.py
      hash: md5
      md5: 28d3a742b686a0b626e5bf5987230372
      size: 3046
    - path: src/autograsp/label_quality.py
      hash: md5
      md5: 22eefcb7a57d75d0747754e84f4d8013
      size: 7630
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/qa.py
      hash: md5
      md5: 16e174836de3e3fe4b3a14b594cefa6d
      size: 11389
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/shapes.py
      hash: md5
      md5: f9c71ef2fefbf42c2a9230c4cfcd7345
      size: 27552
    - path: src/autograsp/validity.py
      hash: md5
      md5: 17da82dd5b05d8e2f53ee41152878062
      size: 8143
    - path: src/autograsp/viz.py
      hash: md5
      md5: 326de42a3af57d319a4716df99d024c2
      size: 6887
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/qa.py
      hash: md5
      md5: 95c017ef2928484bb8f56c003e6bd8b5
      size: 1977
    params:
      params.yaml:
        diff:
          method: adaptive
          k: 4.0
          min_m: 0.004
          a: 0.004
          b: 0.0
          c: 0.0
          paper_threshold: 8
        grasps:
          per_object: 10
          spread: 0.2
          end_margin: 0.1
          open_margin: 0.3
          jaw_width_m: 0.04
          jaw_width_px: 12
          skeleton_scale: 0.5
          propagate: true
          propagate_margin_m: 0.013
          propagate_noise_px: 4
          propagate_bumps: true
          propagate_guard: beside
          propagate_above_m: 0.005
          propagate_inside_m: 0.0
          propagate_band_above_m: 0.02
          propagate_clear_m: 0.08
          opening: chord
          border: fill
          hollow: rim
          antipodal: none
          ablate: none
        qa:
          objects: any
          min_area_cm2: 10.0
          max_area_cm2: 2500.0
          max_large_components: 1
          min_largest_share: 0.75
          max_motion_px: 0.7
          max_motion_fit_px: 3.5
          max_outside_change: 0.1
          max_shrunk_cm2: 30.0
          min_spine_cm: 3.0
          min_elongation: 1.3
          max_opening_dev: 0.6
          bad_iou: 0.7
        refine:
          open_px: 5
          close_px: 7
          sigma: 1.0
          large_component_cm2: 36.0
          settle_depth_ratio: 0.4
          settle_rgb_ratio: 0.5
          join_unread: false
          objects_per_pair: 1
          moved_max_m: 0.04
          moved_match: 0.5
          shrunk_min_width_m: 0.01
        validity:
          max_angle_deg: 20
          min_open: 0.9
          max_open: 1.8
    outs:
    - path: data/qa.parquet
      hash: md5
      md5: 3cf93d4bd87fe20a87098d25f9cdf5ff
      size: 2596
    - path: reports/figures/labels
      hash: md5
      md5: 87a3620ce9732aefa3daf41055d5e2fd.dir
      size: 683434
      nfiles: 3
    - path: reports/labels.json
      hash: md5
      md5: 53d1cf0f2001cdfb8612019b18d4d740
      size: 1248
    - path: reports/qa
      hash: md5
      md5: 7888780693d354b18c2ec04df66095f6.dir
      size: 6744211
      nfiles: 159
  augment:
    cmd: python stages/augment.py
    deps:
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/grasps.parquet
      hash: md5
      md5: 92f37679c7ed0107ad1e420890991d10
      size: 52886
    - path: data/manual.parquet
      hash: md5
      md5: 1c338942bb8afaf1a078ad49df1ed24f
      size: 35822
    - path: data/pairs.parquet
      hash: md5
      md5: ed2ef431b531e4304fc95623b1913227
      size: 39673
    - path: data/qa.parquet
      hash: md5
      md5: 3cf93d4bd87fe20a87098d25f9cdf5ff
      size: 2596
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/augment.py
      hash: md5
      md5: 454deeab1f0fc574b834434907bb2496
      size: 16534
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/augment.py
      hash: md5
      md5: dd36065a5baf48bcf717d912fab425f4
      size: 1676
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/model.py
      hash: md5
      md5: 22289657020f54de305a576b37b35292
      size: 3660
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/height.py
      hash: md5
      md5: 23dfa7d99c8875d1740947ffac8354ea
      size: 4991
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/seeding.py
      hash: md5
      md5: c22d290daa661b54c818608dab8c0868
      size: 467
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/augment.py
      hash: md5
      md5: 2e2fb6b23e1a3621ab5fdabcdb0cabe2
      size: 1802
    params:
      params.yaml:
        augment:
          factor: 100
          size: 227
          crop_px: 480
          max_shift_px: 60
          shard_size: 1000
          with_depth: true
          workspace_share: 0.5
          zoom:
          - 0.5
          - 1.0
          cleared_views: 300
        model.input: rgh
        seed: 0
        workers: 2
    outs:
    - path: data/augmented
      hash: md5
      md5: f79d819452dedd22db5fa9b9e86d1ad6.dir
      size: 607991624
      nfiles: 11
  train:
    cmd: python stages/train.py
    deps:
    - path: data/augmented
      hash: md5
      md5: f79d819452dedd22db5fa9b9e86d1ad6.dir
      size: 607991624
      nfiles: 11
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/augment.py
      hash: md5
      md5: 454deeab1f0fc574b834434907bb2496
      size: 16534
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/augment.py
      hash: md5
      md5: dd36065a5baf48bcf717d912fab425f4
      size: 1676
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/model.py
      hash: md5
      md5: 22289657020f54de305a576b37b35292
      size: 3660
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/height.py
      hash: md5
      md5: 23dfa7d99c8875d1740947ffac8354ea
      size: 4991
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/model
      hash: md5
      md5: 43f861f5d2a5c87680a67effc363f3fc.dir
      size: 124249
      nfiles: 12
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/seeding.py
      hash: md5
      md5: c22d290daa661b54c818608dab8c0868
      size: 467
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/train.py
      hash: md5
      md5: 4176fec78acede7e29df580e1b604bf6
      size: 3152
    params:
      params.yaml:
        augment:
          factor: 100
          size: 227
          crop_px: 480
          max_shift_px: 60
          shard_size: 1000
          with_depth: true
          workspace_share: 0.5
          zoom:
          - 0.5
          - 1.0
          cleared_views: 300
        model:
          family: frcnn
          backbone: resnet18
          backbone_weights: ''
          angle_bins: 19
          input: rgh
          norm: batch
          anchors: fitted
          anchor_sizes:
          - 8
          - 16
          - 24
          - 28
          aspect_ratios:
          - 0.5
          - 1.0
          - 2.0
          rpn_pre_nms_train: 300
          rpn_post_nms_train: 150
          rpn_pre_nms_test: 300
          rpn_post_nms_test: 50
          roi_batch: 64
          roi_sampling: 1
          head_width: 256
          grconv_width: 16
          grconv_blocks: 5
        profiles:
          cpu: {}
          paper:
            backbone: resnet50
            iterations: 50000
            batch_size: 8
            device: cuda
            roi_batch: 128
            roi_sampling: 2
            rpn_pre_nms_train: 600
            rpn_post_nms_train: 300
            lr: 0.0001
            schedule: constant
            warmup_steps: 0
        seed: 0
        train:
          profile: cpu
          labels: auto
          iterations: 1500
          batch_size: 4
          lr: 0.0003
          schedule: cosine
          warmup_steps: 100
          device: auto
          checkpoint_every: 250
          threads: 2
          seed: 2
          data: memory
          shuffle_buffer: 1000
          loader_workers: 0
          processes: 1
    outs:
    - path: models/detector.pt
      hash: md5
      md5: 77e01bdddefa417c92b5101bbf15df1e
      size: 26816797
    - path: reports/train/metrics.json
      hash: md5
      md5: 043d66a514aaf78c8fd2f861a82fa311
      size: 271
    - path: reports/train/plots
      hash: md5
      md5: a6c0eccb81c9a5933056e97cb711f1e8.dir
      size: 179938
      nfiles: 5
    - path: reports/train/summary.json
      hash: md5
      md5: a2d0b6c7c98ac7f675843bb1b8389a83
      size: 206
  evaluate:
    cmd: python stages/evaluate.py
    deps:
    - path: data/augmented
      hash: md5
      md5: f79d819452dedd22db5fa9b9e86d1ad6.dir
      size: 607991624
      nfiles: 11
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/grasps.parquet
      hash: md5
      md5: 92f37679c7ed0107ad1e420890991d10
      size: 52886
    - path: data/manual.parquet
      hash: md5
      md5: 1c338942bb8afaf1a078ad49df1ed24f
      size: 35822
    - path: data/qa.parquet
      hash: md5
      md5: 3cf93d4bd87fe20a87098d25f9cdf5ff
      size: 2596
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: models/final.pt
      hash: md5
      md5: 77e01bdddefa417c92b5101bbf15df1e
      size: 26816797
    - path: reports/train/plots
      hash: md5
      md5: a6c0eccb81c9a5933056e97cb711f1e8.dir
      size: 179938
      nfiles: 5
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/augment.py
      hash: md5
      md5: 454deeab1f0fc574b834434907bb2496
      size: 16534
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/augment.py
      hash: md5
      md5: dd36065a5baf48bcf717d912fab425f4
      size: 1676
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/domain.py
      hash: md5
      md5: f3c4b08ffb0dc4737d8d96b75e0501f3
      size: 5123
    - path: src/autograsp/config/evaluate.py
      hash: md5
      md5: 1a5e34d3bba1032c92631fd96b62a119
      size: 1840
    - path: src/autograsp/config/finetune.py
      hash: md5
      md5: 0f67766d931c75ee4049fc44a3467f22
      size: 1126
    - path: src/autograsp/config/heap.py
      hash: md5
      md5: a4f14f9aefe4024a1b443d4d91ef95a2
      size: 2154
    - path: src/autograsp/config/mixed.py
      hash: md5
      md5: 673ee9f7f10ec3036064f278248f69e1
      size: 2421
    - path: src/autograsp/config/model.py
      hash: md5
      md5: 22289657020f54de305a576b37b35292
      size: 3660
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/config/sensor.py
      hash: md5
      md5: 58c31d3e54a9facf15dfac4e7d8f8f90
      size: 4636
    - path: src/autograsp/config/sim.py
      hash: md5
      md5: 922683540b52b9c21adfaeea8f404fec
      size: 2770
    - path: src/autograsp/config/validity.py
      hash: md5
      md5: a0f7d8b660d68ba9f42aab65bdca8355
      size: 487
    - path: src/autograsp/covered.py
      hash: md5
      md5: 4f9aa3d7722c061c85dd34c59e4b6d5a
      size: 8901
    - path: src/autograsp/evaluate.py
      hash: md5
      md5: d90cb1a39a69f0990ba628b7dd657cee
      size: 31321
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/grasp3d.py
      hash: md5
      md5: 093a0b80a2a5f7bbb006547caa3ed3ce
      size: 1327
    - path: src/autograsp/height.py
      hash: md5
      md5: 23dfa7d99c8875d1740947ffac8354ea
      size: 4991
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/model
      hash: md5
      md5: 43f861f5d2a5c87680a67effc363f3fc.dir
      size: 124249
      nfiles: 12
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/plots.py
      hash: md5
      md5: 5fe2163cbb359d8c962298a11f3ed0cd
      size: 8097
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/reference.py
      hash: md5
      md5: 48378b36845c98b22a6215228bce4249
      size: 7410
    - path: src/autograsp/seeding.py
      hash: md5
      md5: c22d290daa661b54c818608dab8c0868
      size: 467
    - path: src/autograsp/shapes.py
      hash: md5
      md5: f9c71ef2fefbf42c2a9230c4cfcd7345
      size: 27552
    - path: src/autograsp/validity.py
      hash: md5
      md5: 17da82dd5b05d8e2f53ee41152878062
      size: 8143
    - path: src/autograsp/viz.py
      hash: md5
      md5: 326de42a3af57d319a4716df99d024c2
      size: 6887
    - path: src/autograsp/workspace.py
      hash: md5
      md5: 088454bf76ef534e25b20d3504427f63
      size: 4302
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/evaluate.py
      hash: md5
      md5: 2dfa82483995d212b944d4501c8f8c9d
      size: 3414
    params:
      params.yaml:
        evaluate:
          score_threshold: 0.3
          nms_iou: 0.3
          top_k: 10
          rect_iou: 0.25
          rect_angle_deg: 30
          bootstrap: 1000
          free_rects_per_log: 5
          view: frame
          covered_rise_m: 0.015
          covered_scan_m: 0.5
          covered_end: support
          workspace: support
          view_scales:
          - 1.4
          - 1.0
          - 0.7
          - 0.5
          lead_scale: 0.0
        finetune.frames: 0
        seed: 0
        sim.jaw_width_m: 0.04
        sim.manual_open_factor: 1.3
        train.labels: auto
        train.threads: 2
        validity:
          max_angle_deg: 20
          min_open: 0.9
          max_open: 1.8
    outs:
    - path: data/eval
      hash: md5
      md5: 7146dfe227cf4fe5bc31ff3502e43865.dir
      size: 52709
      nfiles: 1
    - path: reports/figures/loss_curves.png
      hash: md5
      md5: f6f4bf2c749be8da0214781f551d900f
      size: 120704
    - path: reports/figures/predictions.png
      hash: md5
      md5: f2cea27d2fb6c872752b795b80d6c37a
      size: 618983
    - path: reports/figures/valid_vs_threshold.png
      hash: md5
      md5: 1e0db3948b2ab424a04f43c6ad3eefa0
      size: 42576
    - path: reports/metrics.json
      hash: md5
      md5: 1fc3f7bc87fa166f72351271e502706b
      size: 1399
    - path: reports/plots/valid_vs_threshold.csv
      hash: md5
      md5: 8f8d3f08d62e80b4a3321951e467e97e
      size: 635
  trials:
    cmd: python stages/trials.py
    deps:
    - path: data/frames.parquet
      hash: md5
      md5: e4f0a351911c679f11533f8a520f5c3d
      size: 11411
    - path: data/manual.parquet
      hash: md5
      md5: 1c338942bb8afaf1a078ad49df1ed24f
      size: 35822
    - path: data/raw
      hash: md5
      md5: f3e3608fa8c3783991eb408e9e157891.dir
      size: 62216973
      nfiles: 746
    - path: models/final.pt
      hash: md5
      md5: 77e01bdddefa417c92b5101bbf15df1e
      size: 26816797
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/augment.py
      hash: md5
      md5: 454deeab1f0fc574b834434907bb2496
      size: 16534
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/augment.py
      hash: md5
      md5: dd36065a5baf48bcf717d912fab425f4
      size: 1676
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/domain.py
      hash: md5
      md5: f3c4b08ffb0dc4737d8d96b75e0501f3
      size: 5123
    - path: src/autograsp/config/heap.py
      hash: md5
      md5: a4f14f9aefe4024a1b443d4d91ef95a2
      size: 2154
    - path: src/autograsp/config/mixed.py
      hash: md5
      md5: 673ee9f7f10ec3036064f278248f69e1
      size: 2421
    - path: src/autograsp/config/model.py
      hash: md5
      md5: 22289657020f54de305a576b37b35292
      size: 3660
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/config/sensor.py
      hash: md5
      md5: 58c31d3e54a9facf15dfac4e7d8f8f90
      size: 4636
    - path: src/autograsp/config/trials.py
      hash: md5
      md5: 8f2e54329a0e1f01f192266994ac6c03
      size: 6894
    - path: src/autograsp/covered.py
      hash: md5
      md5: 4f9aa3d7722c061c85dd34c59e4b6d5a
      size: 8901
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/grasp3d.py
      hash: md5
      md5: 093a0b80a2a5f7bbb006547caa3ed3ce
      size: 1327
    - path: src/autograsp/height.py
      hash: md5
      md5: 23dfa7d99c8875d1740947ffac8354ea
      size: 4991
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/model/__init__.py
      hash: md5
      md5: 8161aec98f0ba12d634dbc016f2bc0ac
      size: 212
    - path: src/autograsp/model/data.py
      hash: md5
      md5: 68e61786eb23ff80e954267fdbe00197
      size: 4010
    - path: src/autograsp/model/detector.py
      hash: md5
      md5: 166f11d32104c556b932e7eb2a9c1155
      size: 11037
    - path: src/autograsp/model/grconv.py
      hash: md5
      md5: 486d2ac4b1f65a0ea454b3605690f598
      size: 9633
    - path: src/autograsp/model/onnx.py
      hash: md5
      md5: 72ce8cff8facdc83b9cf9196239a6355
      size: 14736
    - path: src/autograsp/model/predict.py
      hash: md5
      md5: b9aaa6ab63f0abfd2c5e5e32e21875c0
      size: 31026
    - path: src/autograsp/model/tiles.py
      hash: md5
      md5: ef6a56689cac04716a1f0117a40ab0d3
      size: 10059
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/reference.py
      hash: md5
      md5: 48378b36845c98b22a6215228bce4249
      size: 7410
    - path: src/autograsp/seeding.py
      hash: md5
      md5: c22d290daa661b54c818608dab8c0868
      size: 467
    - path: src/autograsp/shapes.py
      hash: md5
      md5: f9c71ef2fefbf42c2a9230c4cfcd7345
      size: 27552
    - path: src/autograsp/sim/__init__.py
      hash: md5
      md5: c8c77d619885d25bebcd50febb540edb
      size: 211
    - path: src/autograsp/sim/camera.py
      hash: md5
      md5: 1eb384a1f0045134e40adb8f93d0bc72
      size: 2897
    - path: src/autograsp/sim/domain.py
      hash: md5
      md5: 9092331ef9e3003270c4da85077b4c40
      size: 8505
    - path: src/autograsp/sim/gripper.py
      hash: md5
      md5: 11ff3f640832f77882840dea2286587c
      size: 21126
    - path: src/autograsp/sim/rebuild.py
      hash: md5
      md5: 6c3b897d238d1955afc412d40bdfa9bf
      size: 14051
    - path: src/autograsp/sim/record.py
      hash: md5
      md5: e06d48ee19da6b39c7bdb715700812ad
      size: 22503
    - path: src/autograsp/sim/scene.py
      hash: md5
      md5: f23dae973d19a2fc46591d1dae76d2a1
      size: 28013
    - path: src/autograsp/sim/sensor.py
      hash: md5
      md5: 3990439af581d306deddb41b7da0a491
      size: 15867
    - path: src/autograsp/sim/texture.py
      hash: md5
      md5: 14086869561911abdf3314a135ae6927
      size: 4626
    - path: src/autograsp/trials
      hash: md5
      md5: 955aced634be9c7ec951123173e2f96e.dir
      size: 35640
      nfiles: 4
    - path: src/autograsp/viz.py
      hash: md5
      md5: 326de42a3af57d319a4716df99d024c2
      size: 6887
    - path: src/autograsp/workspace.py
      hash: md5
      md5: 088454bf76ef534e25b20d3504427f63
      size: 4302
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/trials.py
      hash: md5
      md5: 0c9bdec6d0fa0d7a27c56b6d6cddd667
      size: 2101
    params:
      params.yaml:
        seed: 0
        trials:
          max_frames: 40
          clearing_piles: 3
          clear_naive: true
          max_failures: 3
          max_picks_per_log: 1.5
          score_threshold: 0.0
          nms_iou: 0.3
          view: frame
          covered_rise_m: 0.015
          covered_end: support
          workspace: support
          view_scales:
          - 1.4
          - 1.0
          - 0.7
          - 0.5
          lead_scale: 0.0
          naive_window_px: 20
          naive_band_m: 0.01
          naive_open_frac: 0.9
          figure_trials: 4
          threads: 2
          workers: 2
          gripper:
            finger_length_m: 0.06
            finger_width_m: 0.022
            finger_thickness_m: 0.01
            max_opening_m: 0.085
            force_n: 40.0
            lift_m: 0.15
            hold_s: 1.0
            approach_clearance_m: 0.08
            depth_frac: 0.25
            approach_speed_m_s: 0.1
            lift_speed_m_s: 0.1
            close_speed_m_s: 0.05
            finger_friction: 1.0
            palm_height_m: 0.02
            arm_force_n: 500.0
            success_rise_frac: 0.5
            disturb_m: 0.02
            max_steps: 3000
            stop_force_n: 150.0
            approach: vertical
            centre_depth_frac: 0.5
    outs:
    - path: data/trials.parquet
      hash: md5
      md5: 1603f13373773d26ebfe325cf9dd2a0b
      size: 23357
    - path: reports/figures/trials.png
      hash: md5
      md5: 045089e81b221516eff63e1509dbd8cf
      size: 388323
    - path: reports/trials.json
      hash: md5
      md5: 53e34b93302af10cc1f562ea497943f5
      size: 3135
  finetune:
    cmd: python stages/finetune.py
    deps:
    - path: data/augmented
      hash: md5
      md5: f79d819452dedd22db5fa9b9e86d1ad6.dir
      size: 607991624
      nfiles: 11
    - path: models/detector.pt
      hash: md5
      md5: 77e01bdddefa417c92b5101bbf15df1e
      size: 26816797
    - path: src/autograsp/__init__.py
      hash: md5
      md5: 4142a47a2c85ee008cb2cdd9502593e4
      size: 417
    - path: src/autograsp/augment.py
      hash: md5
      md5: 454deeab1f0fc574b834434907bb2496
      size: 16534
    - path: src/autograsp/config/__init__.py
      hash: md5
      md5: 3e418849f2e24f848b4dee54b587fea8
      size: 2645
    - path: src/autograsp/config/augment.py
      hash: md5
      md5: dd36065a5baf48bcf717d912fab425f4
      size: 1676
    - path: src/autograsp/config/core.py
      hash: md5
      md5: 7eb6425ddbb2b73023467f55ab44cc24
      size: 9165
    - path: src/autograsp/config/finetune.py
      hash: md5
      md5: 0f67766d931c75ee4049fc44a3467f22
      size: 1126
    - path: src/autograsp/config/model.py
      hash: md5
      md5: 22289657020f54de305a576b37b35292
      size: 3660
    - path: src/autograsp/config/params.py
      hash: md5
      md5: dc566177690e0598b77fa77283c099e8
      size: 4597
    - path: src/autograsp/covered.py
      hash: md5
      md5: 4f9aa3d7722c061c85dd34c59e4b6d5a
      size: 8901
    - path: src/autograsp/exact.py
      hash: md5
      md5: fd401d0214f21cd93aab66aa7125815e
      size: 3156
    - path: src/autograsp/grasp3d.py
      hash: md5
      md5: 093a0b80a2a5f7bbb006547caa3ed3ce
      size: 1327
    - path: src/autograsp/height.py
      hash: md5
      md5: 23dfa7d99c8875d1740947ffac8354ea
      size: 4991
    - path: src/autograsp/io
      hash: md5
      md5: 0378282f343e100c7620f0efc00449b5.dir
      size: 191928
      nfiles: 30
    - path: src/autograsp/keys.py
      hash: md5
      md5: 8f97a5bda47d16887c0db20119b3764b
      size: 1405
    - path: src/autograsp/model
      hash: md5
      md5: 43f861f5d2a5c87680a67effc363f3fc.dir
      size: 124249
      nfiles: 12
    - path: src/autograsp/paths.py
      hash: md5
      md5: 6f5ff913933c556cb6d9fb029c216b70
      size: 2989
    - path: src/autograsp/plane.py
      hash: md5
      md5: 04a9d19fced2a744bf694783efeaaf4f
      size: 3208
    - path: src/autograsp/rect.py
      hash: md5
      md5: 48532103b7e596ba4d0936b48315f487
      size: 16539
    - path: src/autograsp/seeding.py
      hash: md5
      md5: c22d290daa661b54c818608dab8c0868
      size: 467
    - path: src/autograsp/workspace.py
      hash: md5
      md5: 088454bf76ef534e25b20d3504427f63
      size: 4302
    - path: stages/_common.py
      hash: md5
      md5: ceb9e82ed9e2b31184f3df1aea0cc6f4
      size: 1200
    - path: stages/finetune.py
      hash: md5
      md5: 16945e1a4cba78fe935702c42d3a56f5
      size: 1480
    params:
      params.yaml:
        finetune:
          frames: 0
          iterations: 300
          lr: 0.0001
          schedule: cosine
          warmup_steps: 0
        model:
          family: frcnn
          backbone: resnet18
          backbone_weights: ''
          angle_bins: 19
          input: rgh
          norm: batch
          anchors: fitted
          anchor_sizes:
          - 8
          - 16
          - 24
          - 28
          aspect_ratios:
          - 0.5
          - 1.0
          - 2.0
          rpn_pre_nms_train: 300
          rpn_post_nms_train: 150
          rpn_pre_nms_test: 300
          rpn_post_nms_test: 50
          roi_batch: 64
          roi_sampling: 1
          head_width: 256
          grconv_width: 16
          grconv_blocks: 5
        profiles:
          cpu: {}
          paper:
            backbone: resnet50
            iterations: 50000
            batch_size: 8
            device: cuda
            roi_batch: 128
            roi_sampling: 2
            rpn_pre_nms_train: 600
            rpn_post_nms_train: 300
            lr: 0.0001
            schedule: constant
            warmup_steps: 0
        seed: 0
        train:
          profile: cpu
          labels: auto
          iterations: 1500
          batch_size: 4
          lr: 0.0003
          schedule: cosine
          warmup_steps: 100
          device: auto
          checkpoint_every: 250
          threads: 2
          seed: 2
          data: memory
          shuffle_buffer: 1000
          loader_workers: 0
          processes: 1
    outs:
    - path: models/final.pt
      hash: md5
      md5: 77e01bdddefa417c92b5101bbf15df1e
      size: 26816797
    - path: reports/finetune.json
      hash: md5
      md5: 88c83de0dd8e02e0a08126cc87bde550
      size: 52
