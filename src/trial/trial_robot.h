#pragma once
/// The robot of a trial and its start configuration, from the scenario: Bullet-free (the
/// trial's stages library), so that replay (datasets/) sets up the same arm without a world.
/// trial/trial.h includes it.
#include <Eigen/Core>

#include "core/robot_model.h"
#include "core/scenario.h"

namespace cropsim::trial {

/// The robot of a scenario (built-in arm or robot.urdf); throws InputError naming the key
/// `robot.urdf` and the file.
RobotModel LoadTrialRobot(const Scenario& scenario);

/// The arm's configuration at the start of a trial (robot.start_q, or the built-in ready pose,
/// or mid-range for a URDF); throws InputError naming `robot.start_q`.
Eigen::VectorXd TrialStartConfiguration(const Scenario& scenario, const RobotModel& robot);

/// The built-in arm's ready pose: TCP ≈ (0.35, −0.25, 1.0) m in B, level, heading 0.28 rad; beside
/// the plant rather than before it, which leaves the wrist room to reach fruits behind the stem.
Eigen::VectorXd BuiltInReadyPose();

}  // namespace cropsim::trial
