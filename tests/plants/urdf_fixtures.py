"""The paper's two-link arm as a URDF (point masses at the link ends, planar revolute
joints): shared by the Pinocchio and the tree-dynamics tests of this folder."""

TWO_LINK_URDF = """<?xml version="1.0"?>
<robot name="paper_two_link">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="{l1} 0 0"/><mass value="{m1}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="{l2} 0 0"/><mass value="{m2}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="q1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="100" velocity="10"/></joint>
  <joint name="q2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="{l1} 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="100" velocity="10"/></joint>
</robot>
"""
