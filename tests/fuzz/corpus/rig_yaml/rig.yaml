%YAML:1.0
---
format: hair-rig calibration
format_version: 1
source: "hair-calibrate 0.1.0"
created_utc: "2026-12-13T18:37:45Z"
stations:
   -
      station_id: 1
      depth:
         width: 640
         height: 480
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 525., 0., 3.1950000000000000e+02, 0., 525.,
                2.3950000000000000e+02, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 1.0000000000000001e-01, -2.0000000000000001e-01, 0.,
                0., 5.0000000000000003e-02 ]
      ir:
         width: 640
         height: 480
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 525., 0., 3.1950000000000000e+02, 0., 525.,
                2.3950000000000000e+02, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 1.0000000000000001e-01, -2.0000000000000001e-01, 0.,
                0., 5.0000000000000003e-02 ]
      rgb:
         width: 640
         height: 480
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 525., 0., 3.1950000000000000e+02, 0., 525.,
                2.3950000000000000e+02, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 1.0000000000000001e-01, -2.0000000000000001e-01, 0.,
                0., 5.0000000000000003e-02 ]
      dslr:
         width: 4752
         height: 3168
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 4000., 0., 2.3755000000000000e+03, 0., 4000.,
                1.5835000000000000e+03, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 0., 0., 0., 0., 0. ]
      ir_to_depth_offset_px: [ 5., 4. ]
      rgb_from_depth: !!opencv-matrix
         rows: 4
         cols: 4
         dt: d
         data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0.,
             0., 1. ]
      dslr_from_rgb: !!opencv-matrix
         rows: 4
         cols: 4
         dt: d
         data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0.,
             0., 1. ]
      rig_from_station: !!opencv-matrix
         rows: 4
         cols: 4
         dt: d
         data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0.,
             0., 1. ]
   -
      station_id: 2
      depth:
         width: 640
         height: 480
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 525., 0., 3.1950000000000000e+02, 0., 525.,
                2.3950000000000000e+02, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 1.0000000000000001e-01, -2.0000000000000001e-01, 0.,
                0., 5.0000000000000003e-02 ]
      ir:
         width: 640
         height: 480
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 525., 0., 3.1950000000000000e+02, 0., 525.,
                2.3950000000000000e+02, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 1.0000000000000001e-01, -2.0000000000000001e-01, 0.,
                0., 5.0000000000000003e-02 ]
      rgb:
         width: 640
         height: 480
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 525., 0., 3.1950000000000000e+02, 0., 525.,
                2.3950000000000000e+02, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 1.0000000000000001e-01, -2.0000000000000001e-01, 0.,
                0., 5.0000000000000003e-02 ]
      dslr:
         width: 4752
         height: 3168
         camera_matrix: !!opencv-matrix
            rows: 3
            cols: 3
            dt: d
            data: [ 4000., 0., 2.3755000000000000e+03, 0., 4000.,
                1.5835000000000000e+03, 0., 0., 1. ]
         distortion: !!opencv-matrix
            rows: 1
            cols: 5
            dt: d
            data: [ 0., 0., 0., 0., 0. ]
      ir_to_depth_offset_px: [ 5., 4. ]
      rgb_from_depth: !!opencv-matrix
         rows: 4
         cols: 4
         dt: d
         data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0.,
             0., 1. ]
      dslr_from_rgb: !!opencv-matrix
         rows: 4
         cols: 4
         dt: d
         data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0.,
             0., 1. ]
      rig_from_station: !!opencv-matrix
         rows: 4
         cols: 4
         dt: d
         data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0.,
             0., 1. ]
residuals:
   rgb_reprojection_rms_px: 3.1000000000000000e-01
loop_closure_rotation_deg: 8.0000000000000002e-02
loop_closure_translation_mm: 0.
sessions:
   - calib-0
   - calib-1
