<!-- Detection on one replayed camera: the bag's image_raw/compressed decoded by the blob detector. -->
<launch>
  <node pkg="multicam_localization" type="blob_detector" name="blob_detector">
    <rosparam command="load" file="$(find multicam_localization)/config/blob_classes.yaml"/>
    <param name="compressed" value="true"/>
    <param name="half_resolution" value="true"/>
  </node>
</launch>
