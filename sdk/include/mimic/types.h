// Shared value types that cross the plugin boundary.
//
// Image coordinates throughout mimic: u to the right, v downwards, both normalised to [0, 1]
// over the image's width and height. The image is cut into a grid x grid lattice of cells
// (5 x 5 in the paper), numbered row-major from the top-left: cell = row * grid + col, with
// row = floor(v * grid) and col = floor(u * grid).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace mimic {

struct ImagePoint {
  double u = 0.5;  // [0, 1], to the right
  double v = 0.5;  // [0, 1], downwards
};

// Cell of a point on a grid x grid lattice; points on the right/bottom edge fall in the last cell.
int CellOf(double u, double v, int grid);
// Centre of a cell, in normalised image coordinates.
ImagePoint CellCenter(int cell, int grid);

enum class LabelKind { kHand, kRobot };
const char* ToString(LabelKind kind);  // "hand", "robot"

// Where something is in a frame, as the source knows it (ground truth in simulation, a human's
// click when labelling).
struct Label {
  LabelKind kind = LabelKind::kHand;
  ImagePoint point;
  bool visible = true;  // false: outside the image or hidden
};

// One camera image with its metadata.
struct Frame {
  cv::Mat image;          // CV_8UC3, BGR, row 0 at the top
  int64_t index = 0;      // 0-based position in the stream since the last Reset()
  double stamp_s = 0.0;   // seconds since the stream started
  std::vector<Label> labels;  // ground truth, when the source knows it

  // The first label of that kind, or nullptr.
  const Label* Find(LabelKind kind) const;
};

// A position estimator's answer for one frame.
struct Estimate {
  int grid = 5;
  std::vector<float> probs;  // grid * grid cell probabilities, row-major, summing to 1
  int cell = -1;             // arg-max cell; -1 if nothing was found
  ImagePoint point;          // best sub-cell position: soft-argmax (probability-weighted mean
                             // of the cell centres) unless the estimator knows better
  double confidence = 0.0;   // probability of the arg-max cell, in [0, 1]

  bool found() const { return cell >= 0; }
};

// Fills cell, point and confidence of `estimate` from its probs (which must hold grid*grid values
// with a positive sum; they are renormalised to sum 1).
void CompleteEstimate(Estimate& estimate);

// Fills `estimate` (grid cells, cell, confidence) from a probability map of h x w values over the
// image, row-major, summing to 1: each cell sums the map's values that fall in it, and the point
// is the map's own expected position, finer than the cells.
void EstimateFromMap(const float* map, int h, int w, int grid, Estimate& estimate);

enum class JointType { kRevolute, kContinuous, kPrismatic };
const char* ToString(JointType type);

// A controllable joint as the robot reports it. Units: rad (revolute/continuous) or m (prismatic).
struct JointInfo {
  std::string name;
  JointType type = JointType::kRevolute;
  double lower = 0.0;         // position limit; ignored for kContinuous
  double upper = 0.0;
  double max_velocity = 1.0;  // rad/s or m/s: a command of +1 asks for this speed
  double max_effort = 0.0;    // N*m or N; 0 if unknown
  // Where a figure came from when the robot had to choose it ("effort: a default, the URDF gives
  // none"), or any other remark `mimic inspect PIPELINE` should show beside the joint; may be empty.
  std::string note;
};

// What a robot's command means (the command interfaces of ros2_control). Every command value is
// normalised to [-1, 1] of a declared range per joint (CommandToJoint):
//   kVelocity  c * max_velocity                      (rad/s or m/s)
//   kPosition  the joint's range [lower, upper] mapped onto [-1, 1]; a continuous joint, or one
//              without limits, c * pi rad             (a position goal, rad or m)
//   kEffort    c * max_effort                         (N*m or N)
enum class CommandKind { kVelocity, kPosition, kEffort };
const char* ToString(CommandKind kind);  // "velocity", "position", "effort"
// Inverse of ToString; false for an unknown word.
bool ParseCommandKind(const std::string& word, CommandKind& kind);

struct RobotInfo {
  std::vector<JointInfo> joints;   // the action has one entry per joint, in this order
  double control_period_s = 1.0 / 30.0;  // how long one Apply() holds its command
  std::string end_effector;        // link name of the tool point
  CommandKind command = CommandKind::kVelocity;  // what Apply()'s values mean
};

// A normalised command value c in [-1, 1] as the joint's physical target of that kind (see
// CommandKind), and back (the result of JointToCommand is not clipped).
double CommandToJoint(const JointInfo& joint, CommandKind kind, double c);
double JointToCommand(const JointInfo& joint, CommandKind kind, double target);

struct JointState {
  std::vector<double> position;  // rad or m, per RobotInfo::joints
  std::vector<double> velocity;  // rad/s or m/s
  double stamp_s = 0.0;          // seconds since Reset()
};

// What the task reports after each Apply(). A robot with no task reports nothing.
struct TaskStatus {
  bool success = false;               // the episode's goal is reached (e.g. the button pressed)
  std::vector<std::string> events;    // fired during the last Apply(), e.g. "button_pressed"
  std::map<std::string, double> values;  // measurements, e.g. {"button_travel_m": 0.004}
};

// One step of experience for an off-policy learner.
struct Transition {
  std::vector<double> observation;
  std::vector<double> action;  // the action executed (after exploration), in [-1, 1]
  double reward = 0.0;
  std::vector<double> next_observation;
  bool terminal = false;  // true if the episode ended by the task (not by a time limit)
};

}  // namespace mimic
