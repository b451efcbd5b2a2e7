"""From photographs to grain kinematics: image sequences, grain segmentation, per-grain digital
image correlation, and synthetic speckle photographs for closed-loop checks (seed 002, Sections
2.3 and 3)."""
