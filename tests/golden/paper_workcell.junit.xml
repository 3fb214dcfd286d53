<?xml version="1.0" encoding="UTF-8"?>
<testsuites name="workcell verify paper_workcell (kinematic)" tests="3" failures="0">
  <testsuite name="workcell verify paper_workcell (kinematic)" tests="3" failures="0">
    <properties>
      <property name="required_clearance_m" value="0.02"/>
      <property name="certified_min_m" value="0.021764002966513613"/>
      <property name="sampled_min_m" value="0.02776412907378803"/>
    </properties>
    <testcase classname="workcell verify paper_workcell (kinematic)" name="rapier_contacts"/>
    <testcase classname="workcell verify paper_workcell (kinematic)" name="ssv_clearance"/>
    <testcase classname="workcell verify paper_workcell (kinematic)" name="model_residual"/>
  </testsuite>
</testsuites>
