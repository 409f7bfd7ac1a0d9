# Velodyne HDL-64E (S2, KITTI-like). Beam table: ros-drivers/velodyne 64e_utexas.yaml (laser_id order;
# ids 0-31 upper block, 32-63 lower block). The file's per-laser dist_correction (raw range calibration)
# is not geometry and is not modelled. Timing: the upper and lower blocks fire together, one laser of each
# per 1.152 us firing, 32 firings per cycle; 1,333,312 points/s / 64 / 10 Hz = 2083.3 -> 2083 columns
# (48.0 us per column). Range 120 m, sigma ~2 cm.
name: hdl-64e
source: ros-drivers/velodyne velodyne_pointcloud/params/64e_utexas.yaml
elevation_deg: [-7.158119359, -6.817821405, 0.317821642, 0.658119089, -6.477650237, -6.13759262, -8.520812108,
  -8.179888338, -5.79763703, -5.457770659, -7.839140445, -7.49855477, -3.080213398, -2.740633682, -5.117982408,
  -4.778259898, -2.401036463, -2.061409148, -4.438590321, -4.098963861, -1.721740319, -1.382017595, -3.759366428,
  -3.419786712, 0.99855498, 1.339140976, -1.042229344, -0.702363027, 1.679888975, 2.020812211, -0.362407383,
  -0.022349783, -22.73788587, -22.226072474, -11.513928214, -11.002113965, -21.714685966, -21.203687071,
  -24.711033606, -24.276321093, -20.693031393, -20.182681365, -23.76296749, -23.250172255, -16.615317958,
  -16.105937818, -19.6725943, -19.162729217, -15.596496206, -15.086953848, -18.557834003, -18.143502775,
  -14.577271472, -14.067404681, -17.634061163, -17.124681023, -10.489829287, -9.97703149, -13.557317616,
  -13.046968442, -9.463679595, -8.949728351, -12.536312764, -12.025314723]
azimuth_offset_deg: [-3.999999969, -2.250000063, 3.999999969, 6.000000167, 0.799999994, 2.250000063, 0.0,
  1.299999937, 4.700000017, 6.499999896, 3.999999969, 6.000000167, -3.900000023, -1.999999985, -4.80000039,
  -2.750000005, 0.499999996, 2.250000063, 0.0, 1.750000013, 4.899999909, 6.250000032, 3.999999969, 6.000000167,
  -3.500000026, -1.999999985, -4.500000125, -2.700000032, 0.600000049, 1.999999985, -0.249999998, 1.70000004,
  -7.000000052, -3.500000026, 5.500000011, 8.499999667, -0.499999996, 3.500000026, -0.999999992, 1.999999985,
  7.000000052, 9.999999709, 6.000000167, 9.49999998, -6.499999896, -3.249999948, -7.999999938, -4.999999855,
  0.0, 3.199999975, -0.999999992, 1.999999985, 7.000000052, 9.49999998, 6.000000167, 9.00000025, -6.000000167,
  -3.500000026, -7.999999938, -4.500000125, 0.0, 2.499999927, -0.999999992, 1.799999879]
firing_offset_us: [0.0, 1.152, 2.304, 3.456, 4.608, 5.76, 6.912, 8.064, 9.216, 10.368, 11.52, 12.672,
  13.824, 14.976, 16.128, 17.28, 18.432, 19.584, 20.736, 21.888, 23.04, 24.192, 25.344, 26.496, 27.648,
  28.8, 29.952, 31.104, 32.256, 33.408, 34.56, 35.712, 0.0, 1.152, 2.304, 3.456, 4.608, 5.76, 6.912, 8.064,
  9.216, 10.368, 11.52, 12.672, 13.824, 14.976, 16.128, 17.28, 18.432, 19.584, 20.736, 21.888, 23.04,
  24.192, 25.344, 26.496, 27.648, 28.8, 29.952, 31.104, 32.256, 33.408, 34.56, 35.712]
beam_origin_offset_m: 0.0
columns: 2083
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.9
max_range_m: 120.0
noise_sigma_a_m: 0.02
noise_sigma_b: 0.0
drop_prob: 0.01
# detection threshold: the datasheet's 50 m at 10 % reflectivity (HDL-64E S2 specification, "50 m (~0.1 reflectivity),
# 120 m (~0.8)"; detection probability not stated, taken as 50 %): 0.1 (10 / 50)^2 = 0.004. Calibrated on public KITTI
# frames it comes out x0.35-0.50 in every held-out fold, but the weak edge returns it keeps would make people's
# reflectivity fall with range (0.37 -> 0.22 from 9 to 34 m), which the real people's does not: not adopted
# (docs/VALIDATION.md, "Against real scans")
weak_drop_intensity: 0.004
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: the driver's range-compensated reflectivity (HDL-64E S3 user manual, appendix F "Intensity
# Compensation vs Distance": the 0-255 intensity byte corrected for distance per laser). KITTI (an HDL-64E)
# stores it as reflectance in [0, 1], clipped to 1. Real KITTI people read 0.23-0.42 with no trend over 9-34 m and
# few weak values (10th percentile 0.13), though the counts need the weak returns (partly covered beams, grazing
# surfaces) that a linear channel reports near 0: the response is compressive (the HDL-64E's per-laser intensity
# responses are non-linear: Levinson and Thrun, "Unsupervised Calibration for Multi-beam Lasers", ISER 2010).
# Calibrated on public KITTI frames (simlidar calibrate's response fit, 10 unoccluded pedestrians, 5.7-24 m, 3 frames):
# gamma 0.50-0.55 in every leave-one-frame-out fold (0.55 on all), the scale 0.75-1.01 (0.81 on all);
# docs/VALIDATION.md, "Against real scans".
intensity_channel: reflectivity
intensity_scale: 0.81
intensity_gamma: 0.55
# Beam and returns: divergence about 2.0 mrad (approximate, both axes; Velodyne HDL-64E figure); horizontally 2.85 mrad as
# calibrated on public KITTI frames (simlidar calibrate on 10 unoccluded pedestrians, 5.7-24 m, in 3 frames: x1.36-1.43
# in every leave-one-frame-out fold; the vertical fit was not consistent across folds, so the datasheet's 2.0 stays;
# docs/VALIDATION.md, "Against real scans"). The HDL-64E S3 manual
# documents strongest, last and dual returns; S2 units report one return (approximate);
# two returns are told apart when about 1 m apart (the VLS-128 manual's figure; approximate for this model). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [2.85, 2.0]}
returns: {mode: strongest, range_resolution_m: 1.0}
