<!-- Launch `myolattice node` on the bundled soleus (or a given model) with its params file.
       ros2 launch myolattice myolattice.launch.xml namespace:=/leg/left model:=/path/to/model.yaml
     Arguments: namespace (default /), model (empty = bundled soleus),
     params_file (default share/myolattice/config/myolattice.params.yaml). -->
<launch>
  <arg name="namespace" default="" description="ROS namespace of the node"/>
  <arg name="model" default="" description="model file; empty = bundled soleus"/>
  <arg name="params_file" default="$(find-pkg-share myolattice)/config/myolattice.params.yaml"
       description="ROS parameter file"/>
  <node pkg="myolattice" exec="myolattice" name="myolattice" namespace="$(var namespace)" output="screen">
    <param from="$(var params_file)"/>
    <param name="model" value="$(var model)"/>
  </node>
</launch>
