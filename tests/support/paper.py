"""The paper's Section V-A set-ups, exactly, for the tests (not a fixture file
of results: every expected number in the tests is the paper's printed value
or follows from these set-ups)."""

import numpy as np

SQ3 = np.sqrt(3.0)
#: V-A-1: camera-to-world transform T_w (x_w = R_cw x_c + t_cw).
R_CW = np.array([[SQ3 / 4, SQ3 / 2, -1 / 4], [3 / 4, -1 / 2, -SQ3 / 4], [-1 / 2, 0, -SQ3 / 2]])
T_CW_1 = np.array([-10.0, 10.0, 30.0])
#: V-A-2: the camera moved by +20 along its own z axis.
T_CW_2 = np.array([-15.0, 10 - 5 * SQ3, 30 - 10 * SQ3])
RADIUS = 4.0
H_MOVE = 20.0

#: The printed image ellipses (A u^2 + B uv + C v^2 + D u + E v + F), e = 1.
#: (the image equation prints -177.45; the camera-frame cone just above it gives
#: the sixth digit, -177.452, which we use)
PRINTED_ELLIPSE_1 = (204.024, -102.452, 225.000, -127.567, -177.452, 66.976)
PRINTED_ELLIPSE_2 = (103.661, -173.205, 160.770, -37.062, -300.000, 267.904)
#: V-A-3: the sphere, image plane at z = 3 (so K = diag(3, 3, 1)).
PRINTED_SPHERE_ELLIPSE = (300.0, -200.0, 255.0, -720.0, -900.0, 1800.0)
SPHERE_CENTER = np.array([20.0, 25.0, 30.0])
SPHERE_RADIUS = 5.0
K_SPHERE = np.diag([3.0, 3.0, 1.0])


def circle_in_camera(t_cw):
    """The world circle x^2 + y^2 = 16, z = 0 in the camera frame of T_w."""
    from estimate import Circle

    center = R_CW.T @ (np.zeros(3) - t_cw)
    normal = R_CW.T @ np.array([0.0, 0.0, 1.0])
    return Circle(center, normal, RADIUS)
