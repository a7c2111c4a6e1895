# Topic map: which topics Sidewalk reads for each robot, and how a robot is recognised.
# Configuration, not code: pass your own file with `sidewalk ingest --topic-map FILE`.
# Topic names and types are SCAND's (see README, "Data").
robots:
  jackal:
    file_name_token: Jackal          # SCAND file names: A_Jackal_AHG_Library_Thu_Oct_28_2.bag
    odometry: [/jackal_velocity_controller/odom, /odometry/filtered]   # nav_msgs/Odometry
    lidar: [/velodyne_points]                                          # sensor_msgs/PointCloud2
    joystick: [/bluetooth_teleop/joy]                                  # sensor_msgs/Joy
    cameras: [/camera/rgb/image_raw/compressed, /left/image_color/compressed,
              /right/image_color/compressed]                           # sensor_msgs/CompressedImage
    # Topics whose presence (with messages) says "this is a Jackal".
    signature: [/bluetooth_teleop/joy, /jackal_velocity_controller/odom,
                /left/image_color/compressed, /camera/rgb/image_raw/compressed]
    base_frame: base_link
    # Used only when the bag has no /tf or /tf_static path from the cloud's frame to base_frame.
    # ut-amrl/ut_jackal launch/velodyne.launch: static TF base_link -> velodyne 0.22 0 0.38.
    lidar_extrinsics: {xyz_m: [0.22, 0.0, 0.38], rpy_deg: [0.0, 0.0, 0.0]}
  spot:
    file_name_token: Spot            # SCAND file names: A_Spot_Butler_LBJ_Sat_Nov_13_104.bag
    odometry: [/odom]
    lidar: [/velodyne_points]
    joystick: [/joystick]
    cameras: [/image_raw/compressed, /spot/camera/frontleft/image/compressed,
              /spot/camera/frontright/image/compressed, /spot/camera/left/image/compressed,
              /spot/camera/right/image/compressed, /spot/camera/back/image/compressed]
    signature: [/joystick, /image_raw/compressed, /spot/camera/frontleft/image/compressed,
                /spot/odometry/twist, /spot/status/feet]
    base_frame: base_link
    # ut-amrl/spot_autonomy launch/velodyne.launch publishes base_link -> velodyne with z = 1 m
    # (its rotation arguments are unconfirmed, so identity is assumed here).
    lidar_extrinsics: {xyz_m: [0.0, 0.0, 1.0], rpy_deg: [0.0, 0.0, 0.0]}
# Synthetic-only topics written by `sidewalk generate` (never present in real SCAND bags).
synthetic:
  people_gt: /sidewalk/people_gt     # people_msgs/People, odom frame
  marker: /sidewalk/synthetic        # std_msgs/String, JSON with generator parameters
