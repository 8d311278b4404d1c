"""Deployment: ONNX export (:mod:`.onnx_export`, torch) and the robot runtime (torch-free).

The runtime: :class:`~drlth.deploy.navigator.Navigator` (typed timestamped inputs ->
a safe command with a status), the robot YAML (:mod:`.config`), the safety layer
(:mod:`.safety`), the watchdog (:mod:`.watchdog`), ROS 2 bag record / replay
(:mod:`.bag`), message conversion (:mod:`.convert`) and the ROS 2 node (:mod:`.ros2`).
See docs/DEPLOYMENT.md. Nothing is imported here, so ``import drlth.deploy`` stays light.
"""
