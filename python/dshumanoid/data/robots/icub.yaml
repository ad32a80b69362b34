# Robot description of the iCub (icub-models iCubGazeboV2_5): the frames and sensors the
# controller uses. Frames are URDF link names; F/T sensors are named as the robot (or the sim)
# reports them: <sensor>_wrench is (force [N], torque [N.m]) in the frame `ft_frame`, the distal
# side's wrench on the proximal side.
name: iCub
base_frame: root_link
base_forward: [-1.0, 0.0, 0.0]   # root_link x points backwards on the iCub
imu_frame: root_link              # the IMU reads world_R_imu and the gyro in this frame
pelvis_frame: root_link
torso_frame: chest
head_frame: head
feet:
  left:  {frame: l_sole, ft_sensor: l_ankle, ft_frame: l_foot}
  right: {frame: r_sole, ft_sensor: r_ankle, ft_frame: r_foot}
hands:
  left:  {frame: l_hand_dh_frame, ft_sensor: l_wrist, ft_frame: l_hand}   # DH frame at the palm centre
  right: {frame: r_hand_dh_frame, ft_sensor: r_wrist, ft_frame: r_hand}
