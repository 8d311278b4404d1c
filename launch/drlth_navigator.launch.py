"""ROS 2 launch file (Humble, Jazzy) of the drlth Navigator node.

    ros2 launch launch/drlth_navigator.launch.py robot_yaml:=configs/robot/scout.yaml \
        onnx:=/opt/drlth/drlth-town02.onnx

drlth is a pip package, not an ament package, so the node runs as a Python module with
the interpreter of the sourced ROS 2 install (which has rclpy); install drlth into that
interpreter's environment first (docs/DEPLOYMENT.md).
"""

from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    args = [
        DeclareLaunchArgument("robot_yaml", description="the robot description YAML"),
        DeclareLaunchArgument("onnx", default_value="", description="exported policy"),
        DeclareLaunchArgument("publish_rate_hz", default_value="20.0"),
        DeclareLaunchArgument("use_sim_time", default_value="false"),
        DeclareLaunchArgument("python", default_value="python3"),
    ]
    node = ExecuteProcess(
        cmd=[
            LaunchConfiguration("python"),
            "-m",
            "drlth.deploy.ros2",
            "--robot",
            LaunchConfiguration("robot_yaml"),
            "--onnx",
            LaunchConfiguration("onnx"),
            "--ros-args",
            "-p",
            ["publish_rate_hz:=", LaunchConfiguration("publish_rate_hz")],
            "-p",
            ["use_sim_time:=", LaunchConfiguration("use_sim_time")],
        ],
        name="drlth_navigator",
        output="screen",
        sigterm_timeout="5",
    )
    return LaunchDescription([*args, node])
