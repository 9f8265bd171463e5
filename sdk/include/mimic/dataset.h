// Datasets of labelled frames: a folder that people can read without mimic.
//
//   DIR/manifest.json   {"format": "mimic-dataset", "version": 1, "grid": 5, "width": 64,
//                        "height": 64, "count": 1200, "made_by": "collect", "created": "..."}
//   DIR/labels.csv      file,u,v,cell,kind,source      (kind: hand | robot)
//   DIR/images/*.png
//
// u, v are normalised image coordinates (u right, v down, in [0, 1]); cell is the grid cell they
// fall in. DatasetWriter appends a CSV row only after its PNG is safely on disk, and flushes it,
// so a crash or Ctrl-C leaves a dataset that loads, with every frame written before the stop.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "mimic/types.h"

namespace mimic {

struct DatasetItem {
  std::string file;  // relative to the dataset folder, e.g. "images/000123.png"
  ImagePoint point;
  int cell = 0;
  LabelKind kind = LabelKind::kHand;
  std::string source;  // free text: the camera or stage it came from
};

class Dataset {
 public:
  // Reads and validates the manifest and every CSV row (a missing image, a value out of range, a
  // cell that does not match u, v, an unknown kind): each problem is a mimic::Error naming
  // file:line and the field. Images are read on demand.
  static Dataset Load(const std::filesystem::path& dir);

  const std::filesystem::path& dir() const { return dir_; }
  int grid() const { return grid_; }
  const std::vector<DatasetItem>& items() const { return items_; }
  size_t size() const { return items_.size(); }
  // The image of item i, CV_8UC3 BGR; throws mimic::Error naming the file if it cannot be read.
  cv::Mat Image(size_t i) const;

 private:
  std::filesystem::path dir_;
  int grid_ = 5;
  std::vector<DatasetItem> items_;
};

class DatasetWriter {
 public:
  // Opens `dir` for writing. An existing dataset there is continued (its rows kept, new images
  // numbered after them) if it has the same grid; otherwise mimic::Error.
  DatasetWriter(const std::filesystem::path& dir, int grid, std::string made_by);
  ~DatasetWriter();  // writes the manifest
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Writes the image and its row; returns the item.
  const DatasetItem& Add(const cv::Mat& image, const Label& label, const std::string& source);
  size_t size() const { return items_.size(); }
  // Rewrites manifest.json (atomically); also done by the destructor.
  void WriteManifest();

 private:
  std::filesystem::path dir_;
  int grid_;
  std::string made_by_;
  int width_ = 0, height_ = 0;
  std::vector<DatasetItem> items_;
  std::ofstream csv_;
};

}  // namespace mimic
