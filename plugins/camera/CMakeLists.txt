mimic_add_plugin(mimic_camera
  SOURCES src/register.cc src/pattern_camera.cc
  LINK opencv_core opencv_imgproc)
