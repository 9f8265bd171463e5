#include <mimic/plugin.h>

#include "image_folder.h"
#include "opencv_camera.h"

MIMIC_PLUGIN("mimic_opencv_camera", "0.1.0") {
  registrar.Add<mimic::camera::OpenCvCamera>(
      "opencv_camera", "a webcam, a video file or a stream URL through cv::VideoCapture",
      mimic::camera::OpenCvCamera::Schema());
  registrar.Add<mimic::camera::ImageFolderCamera>(
      "image_folder", "the images of a folder in name order (replays a recording or a dataset)",
      mimic::camera::ImageFolderCamera::Schema());
}
