mimic_add_plugin(mimic_camera
  SOURCES src/register.cc src/pattern_camera.cc
  LINK opencv_core opencv_imgproc)

# A library of its own: OpenCV's videoio and imgcodecs pull in FFmpeg, GStreamer and GDAL
# (about 200 libraries, ~180 ms per process start here), which only pipelines that name these
# components should pay.
mimic_add_plugin(mimic_opencv_camera
  SOURCES src/register_opencv.cc src/opencv_camera.cc src/image_folder.cc
  LINK opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio Threads::Threads)
