"""nuScenes keyframes as mmdetection3d (v1.x) prepares them: a ``.pcd.bin`` sweep (float32 x y z
intensity ring, LiDAR frame) and the info pickle, read only through the restricted unpickler.

The info pickle (``info_version`` 1.x) is ``{"metainfo": {"categories": name -> label, ...},
"data_list": [{"lidar_points": {"lidar_path": ...}, "instances": [{"bbox_3d": [x, y, z, dx, dy,
dz, yaw], "bbox_label_3d": label, "num_lidar_pts": n, ...}]}]}``. mmdetection3d's converter
writes ``bbox_3d`` from ``gt_boxes = [locs, dims[:, [1, 0, 2]], rots]``: the nuScenes box's centre
(its gravity centre, not the bottom), (length, width, height) and its yaw in the LiDAR frame, 0 along
+x; the dataset class shifts it to the bottom only when loading (``origin=(0.5, 0.5, 0.5)``). So
``bbox_3d`` is a Box3D as it stands: counting the sweep's points inside each box gives the stored
``num_lidar_pts`` (docs/REALSCANS.md). The older v0.x ``infos`` layout is refused.
"""

from __future__ import annotations

from pathlib import Path

from simlidar.errors import fail
from simlidar.safe_pickle import load_pickle
from simlidar.realscan.boxes import Box3D

NUSCENES_SENSOR = "hdl-32e"  # LIDAR_TOP: a Velodyne HDL-32E (its ring is stored in the file)


def read_info_boxes(path: str | Path) -> dict[str, list[Box3D]]:
    """LiDAR file name (``lidar_path``'s base name) -> its boxes, from an mmdetection3d v1.x info pickle."""
    path = Path(path)
    info = load_pickle(path, "mmdetection3d info pickle")
    if not isinstance(info, dict) or "data_list" not in info:
        got = "an mmdetection3d v0.x 'infos' pickle" if isinstance(info, dict) and "infos" in info else type(info).__name__
        raise fail(str(path), "data_list", f"an mmdetection3d v1.x info pickle (metainfo + data_list), found {got}")
    categories = (info.get("metainfo") or {}).get("categories") or {}
    names = {int(v): str(k) for k, v in categories.items()} if isinstance(categories, dict) else {}
    out: dict[str, list[Box3D]] = {}
    for i, entry in enumerate(info["data_list"]):
        try:
            lidar = Path(str(entry["lidar_points"]["lidar_path"])).name
            instances = list(entry.get("instances", []))
        except (KeyError, TypeError):
            raise fail(str(path), f"data_list[{i}]", "lidar_points.lidar_path and instances") from None
        boxes = []
        for j, inst in enumerate(instances):
            where = f"data_list[{i}].instances[{j}]"
            try:
                b = [float(v) for v in inst["bbox_3d"]]
                label = int(inst.get("bbox_label_3d", inst.get("bbox_label", -1)))
            except (KeyError, TypeError, ValueError):
                raise fail(str(path), where, "bbox_3d (7 numbers) and bbox_label_3d") from None
            if len(b) < 7 or min(b[3:6]) <= 0:
                raise fail(str(path), f"{where}.bbox_3d", "x y z dx dy dz yaw with positive sizes")
            meta = {k: (v.item() if hasattr(v, "item") else v) for k, v in inst.items()
                    if k in ("num_lidar_pts", "num_radar_pts", "bbox_3d_isvalid")}  # fmt: skip
            boxes.append(Box3D((b[0], b[1], b[2]), (b[3], b[4], b[5]), b[6], names.get(label, str(label)), meta))
        out[lidar] = boxes
    return out
