"""Writes calib.yml and calib.json as OpenCV's own cv2.FileStorage writes a
calibration (what cv2.calibrateCamera users save), for colinear's reader.
Run: python make_opencv_storage.py (needs opencv-python-headless)."""

import cv2
import numpy as np

K = np.array([[6000.0, 0.0, 2002.5], [0.0, 6000.0, 1507.25], [0.0, 0.0, 1.0]])
D = np.array([[-0.12, 0.05, 1e-4, -2e-4, 0.003]])
for name in ("calib.yml", "calib.json"):
    fs = cv2.FileStorage(name, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 4000)
    fs.write("image_height", 3000)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", D)
    fs.write("avg_reprojection_error", 0.21)
    fs.release()
