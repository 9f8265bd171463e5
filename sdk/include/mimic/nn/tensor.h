// Tensors of mimic's small neural-network library (mimic::nn), on Eigen.
//
// A Tensor is a batch of n samples of shape (c, h, w), stored channel-major: `m` is a
// (n*h*w) x c column-major matrix, so one channel's planes for the whole batch are contiguous
// (row = sample*h*w + y*w + x). Flat features (h = w = 1) are then simply an n x c matrix, and a
// convolution or a fully connected layer is one matrix product over the whole batch.
#pragma once

#include <string>

#include <Eigen/Core>

namespace mimic::nn {

using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using RowVector = Eigen::Matrix<float, 1, Eigen::Dynamic>;

struct Shape {
  int c = 0, h = 1, w = 1;
  int size() const { return c * h * w; }
  bool operator==(const Shape& o) const { return c == o.c && h == o.h && w == o.w; }
  bool operator!=(const Shape& o) const { return !(*this == o); }
  std::string ToString() const;  // "3x64x64"
};

struct Tensor {
  int n = 0;
  Shape shape;
  Matrix m;

  // Sets the batch size and shape; keeps the storage when the size does not change (no
  // allocation in a steady loop).
  void Resize(int batch, const Shape& s) {
    n = batch;
    shape = s;
    m.resize(static_cast<Eigen::Index>(batch) * s.h * s.w, s.c);
  }
  float& at(int sample, int c, int y, int x) {
    return m(static_cast<Eigen::Index>(sample) * shape.h * shape.w + y * shape.w + x, c);
  }
  float at(int sample, int c, int y, int x) const {
    return m(static_cast<Eigen::Index>(sample) * shape.h * shape.w + y * shape.w + x, c);
  }
};

}  // namespace mimic::nn
