# Ouster OS2-128 (long range). Beam table: ouster_example tests/pcaps/OS-2-128-U1_v2.3.0_1024x10.json (beam_altitude_angles; azimuth_offset_deg = -beam_azimuth_angles, because Ouster
# measures the beam azimuth clockwise and simlidar counter-clockwise; beam_origin_offset_m =
# lidar_origin_to_beam_origin_mm / 1000). Ouster fires all beams of a column at once (offset 0).
# Column 0 points backwards (start_azimuth 180 deg, the Ouster sensor frame's encoder origin).
# Mode 1024x10. Range 240 m; sigma 2 cm + 0.02 % of range.
name: os2-128
source: ouster-lidar/ouster_example tests/pcaps/OS-2-128-U1_v2.3.0_1024x10.json
elevation_deg: [10.76, 10.58, 10.42, 10.24, 10.1, 9.93, 9.76, 9.57, 9.41, 9.24, 9.09, 8.91, 8.75, 8.57,
  8.41, 8.23, 8.08, 7.9, 7.74, 7.55, 7.39, 7.21, 7.03, 6.86, 6.7, 6.53, 6.35, 6.18, 6.02, 5.83, 5.67,
  5.5, 5.32, 5.14, 4.97, 4.81, 4.63, 4.46, 4.28, 4.11, 3.95, 3.76, 3.58, 3.43, 3.24, 3.07, 2.9, 2.72,
  2.55, 2.37, 2.21, 2.03, 1.87, 1.69, 1.51, 1.32, 1.16, 0.98, 0.81, 0.63, 0.46, 0.29, 0.11, -0.05, -0.25,
  -0.42, -0.58, -0.76, -0.93, -1.11, -1.28, -1.45, -1.63, -1.81, -1.97, -2.16, -2.32, -2.5, -2.68, -2.85,
  -3.02, -3.19, -3.37, -3.55, -3.73, -3.9, -4.07, -4.25, -4.4, -4.58, -4.75, -4.94, -5.11, -5.28, -5.46,
  -5.64, -5.8, -5.96, -6.15, -6.32, -6.49, -6.66, -6.84, -7.0, -7.17, -7.35, -7.51, -7.69, -7.86, -8.04,
  -8.22, -8.38, -8.55, -8.72, -8.89, -9.06, -9.23, -9.4, -9.57, -9.74, -9.91, -10.07, -10.24, -10.41,
  -10.58, -10.75, -10.92, -11.09]
azimuth_offset_deg: [-2.07, -0.66, 0.71, 2.08, -2.07, -0.69, 0.7, 2.09, -2.06, -0.67, 0.71, 2.06, -2.06,
  -0.69, 0.71, 2.07, -2.07, -0.69, 0.71, 2.07, -2.07, -0.69, 0.7, 2.08, -2.05, -0.68, 0.69, 2.06, -2.06,
  -0.69, 0.69, 2.07, -2.08, -0.69, 0.69, 2.06, -2.08, -0.69, 0.69, 2.07, -2.08, -0.69, 0.69, 2.05, -2.08,
  -0.7, 0.68, 2.06, -2.09, -0.7, 0.67, 2.05, -2.08, -0.7, 0.68, 2.05, -2.08, -0.71, 0.67, 2.06, -2.08,
  -0.71, 0.68, 2.05, -2.07, -0.71, 0.67, 2.05, -2.08, -0.7, 0.68, 2.05, -2.09, -0.71, 0.66, 2.05, -2.09,
  -0.71, 0.67, 2.05, -2.09, -0.71, 0.66, 2.05, -2.1, -0.71, 0.66, 2.05, -2.09, -0.73, 0.67, 2.05, -2.1,
  -0.72, 0.66, 2.05, -2.09, -0.72, 0.66, 2.05, -2.11, -0.73, 0.69, 2.03, -2.1, -0.72, 0.65, 2.04, -2.11,
  -0.72, 0.67, 2.05, -2.1, -0.72, 0.66, 2.04, -2.11, -0.72, 0.66, 2.04, -2.1, -0.72, 0.65, 2.03, -2.11,
  -0.73, 0.66, 2.04]
firing_offset_us: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
beam_origin_offset_m: 0.013762
columns: 1024
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 1.0
max_range_m: 240.0
noise_sigma_a_m: 0.02
noise_sigma_b: 0.0002
drop_prob: 0.01
# detection threshold: 100 m at 10 % reflectivity, >50 % detection probability, 100 klx, 2048x10 (OS2 rev06 datasheet, as quoted in NVIDIA Isaac Sim's OS2_REV6 lidar config): 0.1 (10 / 100)^2
weak_drop_intensity: 0.001
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: Ouster's REFLECTIVITY channel, "calibrated reflectivity ... scales measured signal photons by range
# and sensor sensitivity to estimate target reflectivity" (Ouster firmware user manual, Calibrated Reflectivity):
# 8 bits, 0-100 for Lambertian targets of 0-100 %, 101-255 retro-reflectors. Reported on [0, 1] (100 %
# Lambertian = 1.0; intensity_scale: 100 gives the native byte), clipped to 1 (simlidar's surfaces are diffuse).
# The SIGNAL channel instead (photon counts, falling with range): a sensor file with base: os2-128,
# intensity_channel: signal and intensity_scale: the counts of a white Lambertian target within 10 m (not published).
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence approximate, 0.09 deg FWHM = 1.57 mrad (half the OS1-128's 0.18 deg: the long-range model's
# narrower beam, as the MAVS simulator's OS2 model has it; no OS2 datasheet figure was found). Strongest return; firmware 2.2+ dual-return profile = mode dual_strongest (approximate);
# range resolution for merging returns: not published, approximate (1 m, as Velodyne). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [1.57, 1.57]}
returns: {mode: strongest, range_resolution_m: 1.0}
