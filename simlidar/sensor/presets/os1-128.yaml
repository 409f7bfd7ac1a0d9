# Ouster OS1-128 (gen 2). Beam table: ouster_example tests/pcaps/OS-1-128_v2.3.0_1024x10.json (beam_altitude_angles; azimuth_offset_deg = -beam_azimuth_angles, because Ouster
# measures the beam azimuth clockwise and simlidar counter-clockwise; beam_origin_offset_m =
# lidar_origin_to_beam_origin_mm / 1000). Ouster fires all beams of a column at once (offset 0).
# Column 0 points backwards (start_azimuth 180 deg, the Ouster sensor frame's encoder origin).
# Mode 1024x10 (also 512x10/20, 1024x20, 2048x10). Range 120 m; sigma 1.5 cm + 0.04 % of range.
name: os1-128
source: ouster-lidar/ouster_example tests/pcaps/OS-1-128_v2.3.0_1024x10.json
elevation_deg: [20.95, 20.67, 20.36, 20.03, 19.73, 19.41, 19.11, 18.76, 18.47, 18.14, 17.82, 17.5, 17.19,
  16.86, 16.53, 16.2, 15.89, 15.56, 15.23, 14.9, 14.57, 14.23, 13.9, 13.57, 13.25, 12.91, 12.57, 12.22,
  11.9, 11.55, 11.2, 10.87, 10.54, 10.18, 9.84, 9.51, 9.15, 8.81, 8.47, 8.11, 7.78, 7.43, 7.08, 6.74,
  6.39, 6.04, 5.7, 5.34, 4.98, 4.64, 4.29, 3.93, 3.58, 3.24, 2.88, 2.53, 2.17, 1.82, 1.47, 1.12, 0.78,
  0.41, 0.07, -0.28, -0.64, -0.99, -1.35, -1.7, -2.07, -2.4, -2.75, -3.11, -3.46, -3.81, -4.15, -4.5,
  -4.86, -5.22, -5.57, -5.9, -6.27, -6.61, -6.97, -7.3, -7.67, -8.01, -8.35, -8.69, -9.05, -9.38, -9.71,
  -10.07, -10.42, -10.76, -11.09, -11.43, -11.78, -12.12, -12.46, -12.78, -13.15, -13.46, -13.8, -14.12,
  -14.48, -14.79, -15.11, -15.46, -15.79, -16.12, -16.45, -16.76, -17.11, -17.44, -17.74, -18.06, -18.39,
  -18.72, -19.02, -19.32, -19.67, -19.99, -20.27, -20.57, -20.92, -21.22, -21.54, -21.82]
azimuth_offset_deg: [-4.21, -1.41, 1.4, 4.22, -4.22, -1.41, 1.4, 4.23, -4.21, -1.4, 1.42, 4.2, -4.22,
  -1.41, 1.4, 4.23, -4.21, -1.41, 1.41, 4.21, -4.22, -1.4, 1.41, 4.2, -4.22, -1.42, 1.4, 4.2, -4.22, -1.41,
  1.42, 4.21, -4.22, -1.41, 1.4, 4.21, -4.2, -1.4, 1.4, 4.22, -4.21, -1.41, 1.41, 4.21, -4.22, -1.41,
  1.4, 4.21, -4.21, -1.41, 1.4, 4.21, -4.2, -1.41, 1.4, 4.21, -4.2, -1.4, 1.41, 4.21, -4.22, -1.4, 1.4,
  4.21, -4.22, -1.42, 1.4, 4.2, -4.2, -1.42, 1.4, 4.22, -4.22, -1.41, 1.4, 4.2, -4.23, -1.41, 1.4, 4.2,
  -4.21, -1.41, 1.4, 4.21, -4.21, -1.41, 1.4, 4.21, -4.22, -1.41, 1.39, 4.21, -4.23, -1.41, 1.39, 4.22,
  -4.23, -1.4, 1.4, 4.2, -4.21, -1.41, 1.41, 4.2, -4.22, -1.42, 1.39, 4.22, -4.24, -1.41, 1.41, 4.22,
  -4.23, -1.41, 1.39, 4.21, -4.23, -1.41, 1.39, 4.2, -4.23, -1.4, 1.39, 4.2, -4.22, -1.42, 1.39, 4.2]
firing_offset_us: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
beam_origin_offset_m: 0.015806
columns: 1024
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.5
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
# 8 bits, 0-100 for Lambertian targets of 0-100 %, 101-255 retro-reflectors. Reported on [0, 1] (100 %
# Lambertian = 1.0; intensity_scale: 100 gives the native byte), clipped to 1 (simlidar's surfaces are diffuse).
# The SIGNAL channel instead (photon counts, falling with range): a sensor file with base: os1-128,
# intensity_channel: signal and intensity_scale: the counts of a white Lambertian target within 10 m (not published).
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence 0.18 deg FWHM = 3.14 mrad (OS1 datasheet listing 16/64/128 channels: 0.18 deg for 128). Single return
# (strongest) by default; firmware 2.2 and later add a dual-return profile (RNG19_RFL8_SIG16_NIR16_DUAL: the
# strongest and second strongest = mode dual_strongest; firmware version approximate);
# range resolution for merging returns: not published, approximate (1 m, as Velodyne). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [3.14, 3.14]}
returns: {mode: strongest, range_resolution_m: 1.0}
