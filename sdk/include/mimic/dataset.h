// Datasets of labelled frames: a folder that people can read without mimic.
//
//   DIR/manifest.json   {"format": "mimic-dataset", "version": 1, "grid": 5, "width": 64,
//                        "height": 64, "count": 1200, "made_by": "collect", "created": "..."}
//   DIR/labels.csv      file,u,v,cell,kind,source      (kind: hand | robot)
//   DIR/frames.csv      file,index,stamp_s             (every image, labelled or not)
//   DIR/images/*.png
//
// u, v are normalised image coordinates (u right, v down, in [0, 1]); cell is the grid cell they
// fall in. An image may carry no label (a recording not yet labelled), or one per kind.
// frames.csv lists every image in stream order with its time stamp; a dataset without it (made
// before it existed, or by hand) has one frame per labelled image. DatasetWriter appends a CSV
// row only after its PNG is safely on disk, and flushes it, so a crash or Ctrl-C leaves a
// dataset that loads, with every frame written before the stop. While a writer has the folder
// open, the manifest says "in_progress": true and its counts may be behind the rows; otherwise
// Load requires them to match, and every image to be width x height.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "mimic/files.h"
#include "mimic/types.h"

namespace mimic {

struct DatasetItem {
  std::string file;  // relative to the dataset folder, e.g. "images/000123.png"
  ImagePoint point;
  int cell = 0;
  LabelKind kind = LabelKind::kHand;
  std::string source;  // free text: the camera or stage it came from
};

// One image of the dataset, labelled or not.
struct DatasetFrame {
  std::string file;     // relative to the dataset folder
  int64_t index = 0;    // position in the stream it was recorded from
  double stamp_s = 0.0; // seconds since that stream started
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
  // Every image in stream order (from frames.csv, or one per labelled file without it).
  const std::vector<DatasetFrame>& frames() const { return frames_; }
  // Image size from the manifest (0 if it has none yet).
  int width() const { return width_; }
  int height() const { return height_; }
  // The image of item i, CV_8UC3 BGR; throws mimic::Error naming the file if it cannot be read.
  cv::Mat Image(size_t i) const;

 private:
  std::filesystem::path dir_;
  int grid_ = 5;
  int width_ = 0, height_ = 0;
  std::vector<DatasetItem> items_;
  std::vector<DatasetFrame> frames_;
};

class DatasetWriter {
 public:
  // Opens `dir` for writing. An existing dataset there is continued (its rows kept, new images
  // numbered after them) if it has the same grid; otherwise mimic::Error. Also refused, with
  // nothing left behind: a folder holding other files (or images/ holding files the dataset does
  // not list), and a dataset another writer has open (the folder is locked, flock, while the
  // writer lives).
  DatasetWriter(const std::filesystem::path& dir, int grid, std::string made_by);
  ~DatasetWriter();  // writes the manifest
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Writes the image and its row; returns the item.
  const DatasetItem& Add(const cv::Mat& image, const Label& label, const std::string& source);
  // Writes one image of a stream with a row per visible label (none is fine: a recording);
  // returns its file name relative to the folder.
  std::string AddFrame(const cv::Mat& image, const std::vector<Label>& labels,
                       const std::string& source, int64_t index, double stamp_s);
  size_t size() const { return items_.size(); }  // labelled items
  size_t frames() const { return frames_; }      // images
  // Rewrites manifest.json (atomically); also done by the destructor.
  void WriteManifest();

 private:
  void Open();  // the constructor's checks and files, once the folder is locked
  std::filesystem::path dir_;
  int grid_;
  std::string made_by_;
  int width_ = 0, height_ = 0;
  std::vector<DatasetItem> items_;
  size_t frames_ = 0;
  int64_t next_number_ = 0;  // images/NNNNNN.png: one past the highest number on disk
  std::ofstream csv_, frames_csv_;
  FolderLock lock_;  // held while the writer lives: one writer per dataset at a time
};

// The labels of a dataset as an editable table, for labelling tools: each (file, kind) has at
// most one label. Save() rewrites labels.csv and the manifest atomically, so an interrupted tool
// loses nothing it saved and never leaves a half-written file.
class LabelBook {
 public:
  // Locks the folder (the FolderLock a DatasetWriter takes: one writer per dataset at a time,
  // so a labeller never reads a recording half written nor two labellers overwrite each other's
  // labels.csv), then loads the dataset (Dataset::Load); throws mimic::Error naming the folder
  // when another process holds it.
  explicit LabelBook(const std::filesystem::path& dir);

  const Dataset& dataset() const { return dataset_; }
  const DatasetItem* Find(const std::string& file, LabelKind kind) const;
  void Set(const std::string& file, LabelKind kind, ImagePoint point, const std::string& source);
  bool Remove(const std::string& file, LabelKind kind);
  size_t size() const { return items_.size(); }
  void Save();

 private:
  FolderLock lock_;  // taken before dataset_ is loaded (members initialise in this order)
  Dataset dataset_;
  std::vector<DatasetItem> items_;
};

}  // namespace mimic
