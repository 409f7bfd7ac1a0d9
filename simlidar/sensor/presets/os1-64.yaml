# Ouster OS1-64 (gen 1). Beam table: ouster_example tests/metadata/2_1_2_os1-991913000010-64_legacy.json (beam_altitude_angles; azimuth_offset_deg = -beam_azimuth_angles, because Ouster
# measures the beam azimuth clockwise and simlidar counter-clockwise; beam_origin_offset_m =
# lidar_origin_to_beam_origin_mm / 1000). Ouster fires all beams of a column at once (offset 0).
# Column 0 points backwards (start_azimuth 180 deg, the Ouster sensor frame's encoder origin).
# Mode 1024x10. Range 120 m; sigma 1.5 cm + 0.04 % of range (+-1.5 cm high SNR .. +-10 cm low SNR).
name: os1-64
source: ouster-lidar/ouster_example tests/metadata/2_1_2_os1-991913000010-64_legacy.json
elevation_deg: [16.729, 16.118, 15.543, 14.995, 14.526, 13.937, 13.381, 12.837, 12.378, 11.801, 11.251,
  10.704, 10.251, 9.693, 9.138, 8.603, 8.149, 7.594, 7.049, 6.513, 6.056, 5.504, 4.961, 4.419, 3.967,
  3.424, 2.881, 2.328, 1.88, 1.337, 0.787, 0.239, -0.205, -0.756, -1.39, -1.854, -2.3, -2.839, -3.386,
  -3.935, -4.391, -4.929, -5.472, -6.028, -6.471, -7.02, -7.563, -8.116, -8.572, -9.112, -9.66, -10.227,
  -10.687, -11.226, -11.777, -12.35, -12.807, -13.347, -13.902, -14.49, -14.968, -15.504, -16.078, -16.679]
azimuth_offset_deg: [-3.073, -0.904, 1.261, 3.384, -3.048, -0.9, 1.235, 3.335, -3.029, -0.915, 1.2, 3.301,
  -3.026, -0.921, 1.179, 3.268, -3.032, -0.933, 1.156, 3.23, -3.028, -0.953, 1.131, 3.209, -3.059, -0.976,
  1.112, 3.182, -3.071, -0.99, 1.087, 3.155, -3.097, -1.014, 1.103, 3.133, -3.118, -1.035, 1.039, 3.116,
  -3.144, -1.061, 1.013, 3.101, -3.178, -1.092, 0.993, 3.089, -3.217, -1.125, 0.972, 3.072, -3.265, -1.159,
  0.949, 3.066, -3.321, -1.204, 0.921, 3.055, -3.381, -1.252, 0.898, 3.071]
firing_offset_us: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
beam_origin_offset_m: 0.012163
columns: 1024
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.8
max_range_m: 120.0
noise_sigma_a_m: 0.015
noise_sigma_b: 0.0004
drop_prob: 0.01
# detection threshold: 40 m at 10 % reflectivity, 100 klx (OS1 Gen1 datasheet, the revision that gives the divergence; detection probability not stated, taken as 50 %): 0.1 (10 / 40)^2
weak_drop_intensity: 0.00625
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: Ouster's REFLECTIVITY channel, "calibrated reflectivity ... scales measured signal photons by range
# and sensor sensitivity to estimate target reflectivity" (Ouster firmware user manual, Calibrated Reflectivity):
# 8 bits, 0-100 for Lambertian targets of 0-100 %, 101-255 retro-reflectors. (This gen-1 table's firmware 2.1 scales the 16-bit
# reflectivity the same way, less rigorously calibrated: approximate.) Reported on [0, 1] (100 %
# Lambertian = 1.0; intensity_scale: 100 gives the native byte), clipped to 1 (simlidar's surfaces are diffuse).
# The SIGNAL channel instead (photon counts, falling with range): a sensor file with base: os1-64,
# intensity_channel: signal and intensity_scale: the counts of a white Lambertian target within 10 m (not published).
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence 0.13 deg FWHM = 2.27 mrad (OS1 datasheet, the revision listing 16/64/128 channels:
# 0.13 deg for 64 and 16 channels). It reports one return, the strongest (same datasheet: "# of returns 1
# (strongest)"; this table's firmware 2.1 has no dual-return profile);
# range resolution for merging returns: not published, approximate (1 m, as Velodyne). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [2.27, 2.27]}
returns: {mode: strongest, range_resolution_m: 1.0}
