<?xml version="1.0"?>
<!-- Empty stand-in written for the nonholo_pin test set (not a copy of the real package):
     the real file only defines sensor macros, which the default configuration never calls. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro"/>
