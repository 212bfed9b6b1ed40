c
<robot name="r">
  <link name="a"/>
  <link name="b"></link>
  <link name="c"><collision><geometry><cylinder radius="6.08" length="0.3"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="2" effort="0"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0.1 0 0" rpy="0.1 0.2 0.3"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" velocity="0.5" effort="1"/></joint>
</robot>
