# A two-axis MEMS raster scanner: designed, not calibrated. The envelope of automotive MEMS
# LiDARs with a resonant fast mirror and a slow vertical mirror (e.g. a 70 x 30 deg field of view):
# 100 lines per frame at 10 Hz (a 500 Hz resonant mirror, both sweep directions used),
# 150,000 shots/s (150 shots per line), 0.5-75 m, 3 cm range noise. The raster repeats every frame.
name: mems-raster
source: designed two-axis MEMS raster (simlidar.sensor.patterns.raster)
pattern: {type: raster, fov_deg: [70.0, 30.0], lines: 100, shot_rate_hz: 150000.0}
elevation_deg: [0.0]
columns: 15000
rate_hz: 10.0
direction: ccw
start_azimuth_deg: 0.0
min_range_m: 0.5
max_range_m: 75.0
noise_sigma_a_m: 0.03
noise_sigma_b: 0.0
drop_prob: 0.0
weak_drop_intensity: 0.0
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: designed. Automotive scanners' drivers report a calibrated reflectivity byte (RoboSense's and
# Velodyne's manuals: 0-100 diffuse, 101-255 retro-reflectors); this one reports it on [0, 1] (100 % diffuse
# = 1.0), clipped to 1, as the other presets do (approximate).
intensity_channel: reflectivity
intensity_scale: 1.0
