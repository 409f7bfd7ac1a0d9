# A Risley-prism rosette in the style of the Livox Mid-40: designed, not calibrated. Pattern
# (Liu et al., "Low-cost retina-like robotic lidars based on incommensurable scanning", IEEE/ASME
# Trans. Mechatronics 2021): two prisms of 9.6 deg deflection each (a 38.4 deg circular field of
# view) turning at 7294 and -4664 rpm. Datasheet: 100,000 shots/s, 1-260 m, 2 cm range noise.
# A frame is 0.1 s of the non-repeating pattern: 10,000 one-ray columns; the next frame continues it.
name: risley-mid40
source: designed Risley rosette after the Livox Mid-40 (simlidar.sensor.patterns.risley)
pattern: {type: risley, deflection_deg: [9.6, 9.6], prism_rpm: [7294.0, -4664.0], shot_rate_hz: 100000.0}
elevation_deg: [0.0]
columns: 10000
rate_hz: 10.0
direction: ccw
start_azimuth_deg: 0.0
min_range_m: 1.0
max_range_m: 260.0
noise_sigma_a_m: 0.02
noise_sigma_b: 0.0
drop_prob: 0.0
weak_drop_intensity: 0.0
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: the Livox driver's point reflectivity, 0-255 (livox_ros_driver CustomPoint.msg "reflectivity,
# 0~255"), range-compensated as the Velodyne and Ouster channels: reported as the calibrated reflectivity on
# [0, 1] (100 % diffuse = 1.0), clipped to 1 (simlidar's surfaces are diffuse). Designed: Livox's byte mapping
# of diffuse targets is not modelled (approximate).
intensity_channel: reflectivity
intensity_scale: 1.0
