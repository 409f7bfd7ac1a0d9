# Waymo Open Dataset top LiDAR: DESIGNED table, the exact per-beam inclinations are not public.
# Published facts: 64 beams, vertical FOV about -17.6 .. +2.4 deg, non-uniform inclinations (denser near the
# horizon), range truncated to 75 m, range images 64 x 2650 at 10 Hz. The table here is
# elevation = 2.4 - 20 * (0.35 u + 0.65 u^2) deg, u = i / 63 (i = 0 top .. 63 bottom): 0.11 deg spacing at the
# top growing linearly to 0.52 deg at the bottom. Firing offsets and azimuth offsets unknown: 0.
name: waymo-top
source: 'designed (not the real Waymo table): 64 beams, -17.6..+2.4 deg, denser near the horizon'
elevation_deg: [2.4, 2.285613505, 2.164676241, 2.037188209, 1.903149408, 1.762559839, 1.615419501, 1.461728395,
  1.301486521, 1.134693878, 0.961350466, 0.781456286, 0.595011338, 0.402015621, 0.202469136, -0.003628118,
  -0.21627614, -0.435474931, -0.66122449, -0.893524817, -1.132375913, -1.377777778, -1.629730411, -1.888233812,
  -2.153287982, -2.42489292, -2.703048627, -2.987755102, -3.279012346, -3.576820358, -3.881179138, -4.192088687,
  -4.509549005, -4.833560091, -5.164121945, -5.501234568, -5.844897959, -6.195112119, -6.551877047, -6.915192744,
  -7.285059209, -7.661476442, -8.044444444, -8.433963215, -8.830032754, -9.232653061, -9.641824137, -10.057545981,
  -10.479818594, -10.908641975, -11.344016125, -11.785941043, -12.23441673, -12.689443185, -13.151020408,
  -13.6191484, -14.09382716, -14.575056689, -15.062836987, -15.557168052, -16.058049887, -16.565482489,
  -17.07946586, -17.6]
azimuth_offset_deg: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
firing_offset_us: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
beam_origin_offset_m: 0.0
columns: 2650
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.5
max_range_m: 75.0
noise_sigma_a_m: 0.02
noise_sigma_b: 0.0
drop_prob: 0.01
weak_drop_intensity: 0.01422
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: the Waymo Open Dataset stores a raw "intensity" per return (range image channel 1) without a
# published calibration or range compensation: kept as the model's raw return energy, falling with range
# (approximate).
intensity_channel: energy
intensity_scale: 1.0
# Beam and returns: the divergence is not public, so there is no footprint (beam.subrays must stay 1 unless you set a
# divergence). The dataset stores two returns per pulse (the first two; simlidar's nearest mode is dual, approximate);
# strongest by default, range resolution approximate (1 m).
returns: {mode: strongest, range_resolution_m: 1.0}
