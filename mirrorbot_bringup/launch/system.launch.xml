<?xml version="1.0"?>
<!-- Copyright 2026 MirrorBot developers
     SPDX-License-Identifier: Apache-2.0

     The whole MirrorBot system (sim, teacher, language, student) in launch XML: the same
     arguments and nodes as system.launch.py (ros2 launch mirrorbot_bringup system.launch.xml).
     Launch XML cannot leave a parameter unset, so weights and out are always given (typed as
     strings: '' means a new model / never save, as in student.yaml) and student_start is not
     offered: use system.launch.py for it. -->
<launch>
  <arg name="mode" default="recognise" description="student mode: train | recognise | perform | auto (run_system.sh --mode; switchable at run time)"/>
  <arg name="model" default="single" description="model of a new student: single | hierarchical (--model)"/>
  <arg name="config" default="paper" description="hyperparameters of a new student: paper | best (--config)"/>
  <arg name="weights" default="" description="student weights (.npz) to load; '' = a new model (--weights)"/>
  <arg name="out" default="" description="where the student saves its weights; '' = never (--out)"/>
  <arg name="total_steps" default="0" description="training length of a new student (--total-steps; 0 = its config's)"/>
  <arg name="seed" default="0" description="seed of the sim, the teacher's perturbations, the language node and the student (--seed)"/>
  <arg name="lockstep" default="false" description="true: the sim steps as soon as the commanded robots answered (--lockstep)"/>
  <arg name="max_real_time_factor" default="0.0" description="lock-step: at most this many sim seconds per wall second (the sim's max_real_time_factor; 0 = as fast as the robots answer; --max-real-time-factor)"/>
  <arg name="teacher" default="true" description="start the teacher and language nodes (false = --no-teacher)"/>
  <arg name="student" default="true" description="start the student node (false = --no-student)"/>
  <arg name="respawn" default="false" description="restart a node that exits (launch respawn=True)"/>
  <arg name="respawn_delay" default="2.0" description="seconds before a node is restarted (with respawn:=true)"/>
  <arg name="log_level" default="info" description="ROS log level of every node: debug | info | warn | error"/>
  <arg name="recovery" default="0.0" description="the teacher's recovery demonstrations: per-step probability of an injected random action (its recovery parameter; best trains offline with 0.1 single, 0.2 hierarchical; --recovery)"/>
  <arg name="recovery_run" default="1.0" description="mean length of an injected run (the teacher's recovery_run; best: 3.0; --recovery-run)"/>

  <node pkg="mirrorbot_ros" exec="sim" name="sim" output="screen" respawn="$(var respawn)" respawn_delay="$(var respawn_delay)" ros_args="--log-level $(var log_level)">
    <param from="$(find-pkg-share mirrorbot_bringup)/config/sim.yaml"/>
    <param name="lockstep" value="$(var lockstep)"/>
    <param name="max_real_time_factor" value="$(var max_real_time_factor)" type="float"/>
    <param name="seed" value="$(var seed)"/>
  </node>
  <group if="$(var teacher)">
    <node pkg="mirrorbot_ros" exec="teacher" name="teacher" output="screen" respawn="$(var respawn)" respawn_delay="$(var respawn_delay)" ros_args="--log-level $(var log_level)">
      <param from="$(find-pkg-share mirrorbot_bringup)/config/teacher.yaml"/>
      <param name="recovery" value="$(var recovery)"/>
      <param name="recovery_run" value="$(var recovery_run)"/>
      <param name="seed" value="$(var seed)"/>
    </node>
    <node pkg="mirrorbot_ros" exec="language" name="language" output="screen" respawn="$(var respawn)" respawn_delay="$(var respawn_delay)" ros_args="--log-level $(var log_level)">
      <param from="$(find-pkg-share mirrorbot_bringup)/config/language.yaml"/>
      <param name="seed" value="$(var seed)"/>
    </node>
  </group>
  <node pkg="mirrorbot_ros" exec="student" name="student" if="$(var student)" output="screen" respawn="$(var respawn)" respawn_delay="$(var respawn_delay)" ros_args="--log-level $(var log_level)">
    <param from="$(find-pkg-share mirrorbot_bringup)/config/student.yaml"/>
    <param name="mode" value="$(var mode)"/>
    <param name="model" value="$(var model)"/>
    <param name="config" value="$(var config)"/>
    <param name="total_steps" value="$(var total_steps)"/>
    <param name="seed" value="$(var seed)"/>
    <param name="weights" value="$(var weights)" type="str"/>
    <param name="out" value="$(var out)" type="str"/>
  </node>
</launch>
