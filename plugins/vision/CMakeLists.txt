mimic_add_plugin(mimic_vision
  SOURCES src/register.cc src/color_marker.cc src/imitation_cnn.cc
  LINK opencv_core opencv_imgproc mimic::nn)
