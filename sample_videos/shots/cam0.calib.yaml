%YAML 1.2
---
format: "puppetcam.intrinsics"
version: 1
calibration_time: "2026-01-01T00:00:00Z"
camera_name: synthetic cam0
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 600., 0., 319.5, 0., 600., 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
rms: -1.
calibrated: 1
views: 0
