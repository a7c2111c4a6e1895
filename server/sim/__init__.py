"""Synthetic SCAND-format ROS1 bags: Sidewalk's embedded default data.

Entry point: :func:`server.sim.generate.generate`. Modules: ``scene`` (static geometry),
``route`` (the lane a bag drives), ``situations`` (scripted social encounters),
``social_force`` (pedestrians), ``demonstrator`` (the tele-operator), ``lidar`` / ``camera``
(sensors), ``teleop`` (joystick encoding), ``bag_writer`` (ROS1 output), ``episode`` (one
bag's simulation loop), ``sidecars`` (CSV/Markdown files beside the bags).
"""
