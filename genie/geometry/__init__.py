"""Geometry: the camera model, its mount on the robot, grids, geodesy, the BEV projection, calibration and
the robot profiles that put them together."""
