<?xml version='1.0' encoding='ASCII'?>
<deformerWeight>
  <headerInfo fileName="good_weights.xml" worldMatrix="1.000000 0.000000 0.000000 0.000000 0.000000 1.000000 0.000000 0.000000 0.000000 0.000000 1.000000 0.000000 0.000000 0.000000 0.000000 1.000000 "/>
  <shape name="shape" group="1" stride="3" size="36" max="36">
    <point index="0" value=" 1.000000 0.000000 1.000000"/>
    <point index="1" value=" 1.000000 0.000000 -1.000000"/>
    <point index="2" value=" -1.000000 0.000000 -1.000000"/>
    <point index="3" value=" -1.000000 0.000000 1.000000"/>
    <point index="4" value=" 1.000000 2.500000 1.000000"/>
    <point index="5" value=" 1.000000 2.500000 -1.000000"/>
    <point index="6" value=" -1.000000 2.500000 -1.000000"/>
    <point index="7" value=" -1.000000 2.500000 1.000000"/>
    <point index="8" value=" 1.000000 5.000000 1.000000"/>
    <point index="9" value=" 1.000000 5.000000 -1.000000"/>
    <point index="10" value=" -1.000000 5.000000 -1.000000"/>
    <point index="11" value=" -1.000000 5.000000 1.000000"/>
    <point index="12" value=" 1.000000 7.500000 1.000000"/>
    <point index="13" value=" 1.000000 7.500000 -1.000000"/>
    <point index="14" value=" -1.000000 7.500000 -1.000000"/>
    <point index="15" value=" -1.000000 7.500000 1.000000"/>
    <point index="16" value=" 1.000000 10.000000 1.000000"/>
    <point index="17" value=" 1.000000 10.000000 -1.000000"/>
    <point index="18" value=" -1.000000 10.000000 -1.000000"/>
    <point index="19" value=" -1.000000 10.000000 1.000000"/>
    <point index="20" value=" 1.000000 12.500000 1.000000"/>
    <point index="21" value=" 1.000000 12.500000 -1.000000"/>
    <point index="22" value=" -1.000000 12.500000 -1.000000"/>
    <point index="23" value=" -1.000000 12.500000 1.000000"/>
    <point index="24" value=" 1.000000 15.000000 1.000000"/>
    <point index="25" value=" 1.000000 15.000000 -1.000000"/>
    <point index="26" value=" -1.000000 15.000000 -1.000000"/>
    <point index="27" value=" -1.000000 15.000000 1.000000"/>
    <point index="28" value=" 1.000000 17.500000 1.000000"/>
    <point index="29" value=" 1.000000 17.500000 -1.000000"/>
    <point index="30" value=" -1.000000 17.500000 -1.000000"/>
    <point index="31" value=" -1.000000 17.500000 1.000000"/>
    <point index="32" value=" 1.000000 20.000000 1.000000"/>
    <point index="33" value=" 1.000000 20.000000 -1.000000"/>
    <point index="34" value=" -1.000000 20.000000 -1.000000"/>
    <point index="35" value=" -1.000000 20.000000 1.000000"/>
  </shape>
  <weights deformer="skinCluster1" source="Lower" shape="shape" layer="0" defaultValue="0.000" size="20" max="19">
    <point index="0" value="1.000"/>
    <point index="1" value="1.000"/>
    <point index="2" value="1.000"/>
    <point index="3" value="1.000"/>
    <point index="4" value="1.000"/>
    <point index="5" value="1.000"/>
    <point index="6" value="1.000"/>
    <point index="7" value="1.000"/>
    <point index="8" value="1.000"/>
    <point index="9" value="1.000"/>
    <point index="10" value="1.000"/>
    <point index="11" value="1.000"/>
    <point index="12" value="1.000"/>
    <point index="13" value="1.000"/>
    <point index="14" value="1.000"/>
    <point index="15" value="1.000"/>
    <point index="16" value="0.500"/>
    <point index="17" value="0.500"/>
    <point index="18" value="0.500"/>
    <point index="19" value="0.500"/>
  </weights>
  <weights deformer="skinCluster1" source="Upper" shape="shape" layer="1" defaultValue="0.000" size="20" max="35">
    <point index="16" value="0.500"/>
    <point index="17" value="0.500"/>
    <point index="18" value="0.500"/>
    <point index="19" value="0.500"/>
    <point index="20" value="1.000"/>
    <point index="21" value="1.000"/>
    <point index="22" value="1.000"/>
    <point index="23" value="1.000"/>
    <point index="24" value="1.000"/>
    <point index="25" value="1.000"/>
    <point index="26" value="1.000"/>
    <point index="27" value="1.000"/>
    <point index="28" value="1.000"/>
    <point index="29" value="1.000"/>
    <point index="30" value="1.000"/>
    <point index="31" value="1.000"/>
    <point index="32" value="1.000"/>
    <point index="33" value="1.000"/>
    <point index="34" value="1.000"/>
    <point index="35" value="1.000"/>
  </weights>
</deformerWeight>
