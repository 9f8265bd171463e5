// The imitate task alone (plugins/tasks): when the robot's event counts. event_from holds the
// event to the demonstration's timing: a button pressed on the way, before the phase the
// demonstration presses in, earns no bonus and is no success, and spends the episode's event.
#include <gtest/gtest.h>

#include <cmath>

#include "imitate.h"

namespace mimic::tasks {
namespace {

struct Episode {
  double bonus = 0;    // the bonus term summed over the episode
  bool success = false;
  std::vector<double> metrics;
};

// A one-joint robot, a demonstration of 11 rows (T = 10 steps); the robot reports its event
// during step `event_step` (0-based), or never when it is negative.
Episode RunEpisode(double event_from, int event_step) {
  ParamSchema schema = Imitate::Schema();
  Params params = schema.Defaults({{"event_from", ParamValue(event_from)}});
  ComponentContext ctx("imitate", "imitate", params, 1, ".", [](const std::string&) { return nullptr; });
  Imitate task(ctx);
  RobotInfo robot;
  JointInfo joint;
  joint.name = "j";
  joint.lower = -1;
  joint.upper = 1;
  joint.max_velocity = 1;
  robot.joints = {joint};
  Demonstration demo;
  for (int t = 0; t <= 10; ++t) {
    demo.stamp_s.push_back(0.1 * t);
    demo.estimate.push_back({0.5, 0.5});
    demo.confidence.push_back(1.0);
  }
  TaskSetup setup;
  setup.robot = &robot;
  setup.grid = 5;
  setup.demonstration = &demo;
  const TaskLayout layout = task.Configure(setup);
  EXPECT_EQ(layout.episode_steps, 10);
  task.Reset(1);
  JointState joints;
  joints.position = {0.0};
  joints.velocity = {0.0};
  TaskInput in;
  in.joints = &joints;
  std::vector<double> obs;
  task.Observe(in, obs);
  Episode e;
  for (int step = 0; step < 10; ++step) {
    TaskStatus status;
    if (step == event_step) status.events = {"button_pressed"};
    in.t = step + 1;
    in.robot_task = &status;
    const StepOutcome out = task.Step(in);
    e.bonus += out.rewards.at(1);
    e.success = e.success || out.success;
    task.Observe(in, obs);
  }
  e.metrics = task.EpisodeMetrics();
  return e;
}

TEST(Imitate, TheEventCountsFromEventFromOnAndAnEarlierOneIsSpent) {
  const Episode any = RunEpisode(0.0, 2);  // by default, any time
  EXPECT_EQ(any.bonus, 5.0);
  EXPECT_TRUE(any.success);
  EXPECT_EQ(any.metrics.at(2), 1.0);  // button_success_rate
  EXPECT_EQ(any.metrics.at(3), 2.0);  // button_step_mean

  const Episode early = RunEpisode(0.6, 2);  // pressed during step 2 of 10, before phase 0.6
  EXPECT_EQ(early.bonus, 0.0);
  EXPECT_FALSE(early.success);
  EXPECT_EQ(early.metrics.at(2), 0.0);
  EXPECT_TRUE(std::isnan(early.metrics.at(3)));

  const Episode on_time = RunEpisode(0.6, 6);  // step 6 of 10: phase 0.6
  EXPECT_EQ(on_time.bonus, 5.0);
  EXPECT_TRUE(on_time.success);
  EXPECT_EQ(on_time.metrics.at(3), 6.0);

  const Episode just_early = RunEpisode(0.6, 5);
  EXPECT_FALSE(just_early.success);
}

}  // namespace
}  // namespace mimic::tasks
