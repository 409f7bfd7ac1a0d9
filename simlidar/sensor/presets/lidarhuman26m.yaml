# LiDARHuman26M (LiDARCap, CVPR 2022) sensor: WORKING ASSUMPTION, the paper does not name its LiDAR.
# Chosen by the paper's point densities (docs/VALIDATION.md): 143.5 points per frame on a person under
# its Table 2 distance mix and 30-450 on one person over 12-28 m, seen from 5 m up tilted 12 deg down.
# An OS1-128 at 2048x10 (0.33 deg between beams over 42.8 deg; the lab's later datasets' sensor) puts
# only 0.47 of that on a person: the paper's densities need twice its vertical density, 128 beams over
# ~22 deg. So this is an OS2-128's beam table (0.17 deg between beams, -11.09..+10.76 deg) and return
# model in mode 2048x10 (2,621,440 points/s): with the paper's population (13 clothed volunteers,
# simlidar.body.population "paper") it gives 143.5 +- 10 % per frame. Tilted 12 deg down from 5 m
# (scene 1, the patio's mount) it sees world elevations -23.1..-1.2 deg: the feet at 12 m, the head at
# 28 m; from 7 m tilted 16 deg (scene 2, the courtyard) the whole 14-24 m band.
# Beam table, noise, drop, beam divergence and returns: the os2-128 preset (ouster_example
# OS-2-128-U1_v2.3.0_1024x10.json; its datasheet notes on divergence and dual returns).
base: os2-128
name: lidarhuman26m
source: assumed OS2-128 beam table (ouster-lidar/ouster_example tests/pcaps/OS-2-128-U1_v2.3.0_1024x10.json), 2048x10
columns: 2048
# Intensity: the os2-128 preset's Ouster REFLECTIVITY on [0, 1] (calibrated, range-compensated; the dataset's
# LiDAR is assumed, see above), stated here as every preset states its channel.
intensity_channel: reflectivity
intensity_scale: 1.0
