"""Writes the COLMAP models of testdata/colmap with pycolmap (4.2.1 here):

    python testdata/colmap/make_colmap_model.py testdata/colmap

- text/ and bin/: one synthesised reconstruction (pycolmap.synthesize_dataset:
  two rigs of one camera each, SIMPLE_RADIAL and OPENCV, 4 frames per rig,
  60 points, 2D points with 0.5 px of noise) in COLMAP's current layout, text
  and binary;
- reference.json: what pycolmap itself says of it: per image its
  cam_from_world (3 x 4), projection centre and, per tracked 2D point, where
  its camera images the 3D point (Camera.img_from_cam, COLMAP's pixels); per
  3D point its coordinates; the mean reprojection error.

colinear's tests read these files and hold its conversions to pycolmap's own
numbers (crates/colinear-formats/tests/colmap.rs)."""

import json
import sys
from pathlib import Path

import numpy as np
import pycolmap


def main(out: Path) -> None:
    o = pycolmap.SyntheticDatasetOptions()
    o.num_rigs = 2
    o.num_cameras_per_rig = 1
    o.num_frames_per_rig = 4
    o.num_points3D = 60
    o.num_points2D_without_point3D = 3
    o.camera_model_id = pycolmap.CameraModelId.SIMPLE_RADIAL
    o.camera_params = [1280.0, 512.0, 384.0, 0.05]
    pycolmap.set_random_seed(7)
    rec = pycolmap.synthesize_dataset(o)
    # The second camera as OPENCV, off-centre, with every one of its terms.
    cam = rec.cameras[2]
    opencv = pycolmap.Camera.create_from_model_name(2, "OPENCV", 1300.0, 1024, 768)
    opencv.params = [1300.0, 1296.0, 515.3, 380.9, -0.04, 0.01, 2e-4, -1e-4]
    rec.cameras[2] = opencv
    del cam
    # Its images' 2D points where it images their 3D points.
    for image_id in rec.images:
        im = rec.images[image_id]
        if im.camera_id == 2:
            pose = im.cam_from_world()
            for p2 in im.points2D:
                if p2.has_point3D():
                    p2.xy = opencv.img_from_cam(pose * rec.points3D[p2.point3D_id].xyz)
    n = pycolmap.SyntheticNoiseOptions()
    n.point2D_stddev = 0.5
    pycolmap.synthesize_noise(n, rec)
    for d, write in (("text", rec.write_text), ("bin", rec.write)):
        (out / d).mkdir(parents=True, exist_ok=True)
        write(str(out / d))
    images = []
    for image_id in sorted(rec.images):
        im = rec.images[image_id]
        cam = rec.cameras[im.camera_id]
        pose = im.cam_from_world()
        projected = []
        for k, p2 in enumerate(im.points2D):
            if p2.has_point3D():
                x = rec.points3D[p2.point3D_id].xyz
                uv = cam.img_from_cam(pose * x)
                projected.append({"point2D_idx": k, "point3D_id": int(p2.point3D_id), "xy": [float(v) for v in uv]})
        images.append(
            {
                "image_id": int(image_id),
                "name": im.name,
                "camera_id": int(im.camera_id),
                "cam_from_world": np.asarray(pose.matrix()).tolist(),
                "projection_center": [float(v) for v in im.projection_center()],
                "projected": projected,
            }
        )
    points = {str(int(i)): [float(v) for v in p.xyz] for i, p in rec.points3D.items()}
    ref = {
        "pycolmap": pycolmap.__version__,
        "mean_reprojection_error_px": rec.compute_mean_reprojection_error(),
        "images": images,
        "points3D": points,
    }
    (out / "reference.json").write_text(json.dumps(ref, indent=1) + "\n")
    print(rec.summary())


if __name__ == "__main__":
    main(Path(sys.argv[1]))
