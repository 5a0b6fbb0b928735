"""`nmm-hri calibrate`: a camera (real or simulated) and, for the hand-eye method, the arm,
driven through the ChArUco calibration of sensors/calibration.py.

It sits beside the command line, above the sensors, the simulator and the robot drivers it
puts together (sensors/ itself imports none of them).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import asdict
from typing import Any

import numpy as np

from nmm_hri.sensors.calibration import (
    DEFAULT_PATH,
    BoardSpec,
    CalibrationError,
    board_on_table_pose,
    calibrate_eye_to_hand,
    calibrate_from_table,
    detect_board,
    opencv,
    save_calibration,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from nmm_hri.cli_args import positive_float, positive_int

    p.add_argument("--method", choices=["table", "gripper"], default="table",
                   help="table: the board lies at a known pose on the table; gripper: the arm "
                        "holds it (hand-eye calibration)")
    p.add_argument("--camera", default="realsense", help="realsense | sim")
    p.add_argument("--serial", help="RealSense serial number")
    p.add_argument("--board", default="5x7", help="squares, e.g. 5x7")
    p.add_argument("--square-m", type=positive_float, default=0.04,
                   help="side of one chessboard square (m)")
    p.add_argument("--marker-m", type=positive_float, default=0.03,
                   help="side of one ArUco marker (m)")
    p.add_argument("--dictionary", default="DICT_5X5_100", help="the ArUco dictionary")
    p.add_argument("--board-pose", default="0.3,0.0,0.0,0.0",
                   help="table: x,y,z,yaw_deg of the board origin in the base frame")
    p.add_argument("--robot", metavar="HOST", help="gripper: the UR controller")
    p.add_argument("--samples", type=positive_int, default=8,
                   help="gripper: board poses to record")
    p.add_argument("--print-board", metavar="PNG", help="write the board image and exit")
    p.add_argument("--out", default=str(DEFAULT_PATH), help="the calibration file to write")


def main(args: argparse.Namespace) -> int:
    sx, sy = (int(v) for v in args.board.lower().split("x"))
    spec = BoardSpec(sx, sy, args.square_m, args.marker_m, args.dictionary)
    if args.print_board:
        opencv().imwrite(args.print_board, spec.image())
        print(f"wrote {args.print_board}: print it at {args.square_m * 100:.1f} cm squares")
        return 0
    from nmm_hri.sensors.camera import make_camera

    camera: Any
    if args.camera == "sim":
        from nmm_hri.sim.world import SimWorld

        camera = make_camera("sim", world=SimWorld("default"))
    else:
        camera = make_camera("realsense", serial=args.serial)
    with camera:
        intr = camera.intrinsics
        dist = getattr(camera, "distortion", ())
        if args.method == "table":
            x, y, z, yaw = (float(v) for v in args.board_pose.split(","))
            pose = detect_board(camera.read().colour, intr, spec, dist)
            T = calibrate_from_table(pose.T_camera_board,
                                     board_on_table_pose(x, y, z, math.radians(yaw)))
            info: dict[str, Any] = {"method": "table", "reprojection_px": pose.reprojection_px,
                                    "corners": pose.corners}
        else:
            if not args.robot:
                raise CalibrationError("--method gripper needs --robot HOST")
            from nmm_hri.robot.grippers import GripperConfig
            from nmm_hri.robot.ur_rtde import URConfig, URRTDERobot

            arm_poses, board_poses = [], []
            with URRTDERobot(URConfig(host=args.robot,
                                      gripper=GripperConfig(kind="none"))) as robot:
                for i in range(args.samples):
                    input(f"sample {i + 1}/{args.samples}: move the arm (freedrive) so the "
                          "camera sees the board, then press Enter ")
                    pose = detect_board(camera.read().colour, intr, spec, dist)
                    arm_poses.append(robot.state().T_base_tool)
                    board_poses.append(pose.T_camera_board)
            T = calibrate_eye_to_hand(arm_poses, board_poses)
            info = {"method": "gripper", "samples": len(arm_poses)}
    path = save_calibration(args.out, T, board=asdict(spec), camera=args.camera, **info)
    print(f"T_base_camera saved to {path}:\n{np.array2string(T, precision=4)}")
    return 0
