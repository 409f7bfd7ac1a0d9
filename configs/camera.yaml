# A LiDAR with a synchronised RGB camera (docs/GENERATE.md, "Cameras"; docs/CAMERA.md): the
# LiDARHuman26M sensor on the patio's mount with KITTI's rectified left colour camera beside it,
# one person walking towards the rig for 1 s. Each sequence gets its images in
# DIR/cameras/<sequence>/<camera>/ (rgb, depth, instance, part, labels) and a cameras/<camera>
# group in its HDF5 file; the LiDARCap export carries each frame's nearest image (image_path).
# simlidar generate configs/camera.yaml --out data/camera
name: camera
seed: 0
duration_s: 1.0
sensors:
  - preset: lidarhuman26m
    cameras:
      - preset: kitti-cam2          # 1242 x 375, the preset's Velodyne->camera extrinsic; fps: the LiDAR's 10 Hz
        spp: 16                     # samples per pixel of the RGB render (the default)
      # - name: side                # or explicit intrinsics, lens distortion and a pose in the LiDAR frame
      #   intrinsics: {fx: 400.0, fy: 400.0, cx: 319.5, cy: 239.5, width: 640, height: 480}
      #   distortion: [-0.1, 0.01, 0.0, 0.0, 0.0]       # k1 k2 p1 p2 k3 (OpenCV's order)
      #   pose: {xyz_m: [0.0, 0.0, -0.1], rpy_deg: [0.0, 0.0, 20.0]}   # 10 cm below, turned 20 deg left
      #   fps: 10.0
      #   exposure_s: 0.005
      # - {calibration: calib/head_cam.yaml}            # an OpenCV / ROS calibration file, relative to this file
scenes: [patio]
motions: [walking]
bodies: {count: 1}
placements:
  - {type: line, from: 20.0, to: 12.0, azimuth_deg: 0.0}
simulation:
  store: all
export:
  lidarcap: true
