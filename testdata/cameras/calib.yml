%YAML 1.2
---
image_width: 4000
image_height: 3000
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6000., 0., 2002.5, 0., 6000., 1507.25, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.12, 0.050000000000000003, 0.0001, -0.00020000000000000001,
       0.0030000000000000001 ]
avg_reprojection_error: 0.20999999999999999
