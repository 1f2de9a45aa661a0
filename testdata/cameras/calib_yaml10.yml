%YAML:1.0
---
calibration_time: "Thu Dec 17 10:00:00 2026"
image_width: 4000
image_height: 3000
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6000., 0., 2002.5, 0., 6000., 1507.25, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -1.2000000000000000e-01, 5.0000000000000003e-02,
       1.0000000000000000e-04, -2.0000000000000001e-04,
       3.0000000000000001e-03 ]
avg_reprojection_error: 2.1e-01
