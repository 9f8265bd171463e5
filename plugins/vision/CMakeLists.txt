mimic_add_plugin(mimic_vision
  SOURCES src/register.cc src/color_marker.cc src/ensemble.cc src/imitation_cnn.cc
  LINK opencv_core opencv_imgproc mimic::nn)

# A library of its own: OpenCV DNN (and the protobuf runtime it carries) is loaded only by
# pipelines that name onnx_estimator.
mimic_add_plugin(mimic_onnx
  SOURCES src/register_onnx.cc src/onnx_estimator.cc
  LINK opencv_core opencv_imgproc opencv_dnn)
