#include "bullet_world.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>
#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <mimic/error.h>

namespace mimic::sim {

namespace {

// Collision groups: the arm touches the table, the button's housing and its cap; not itself.
constexpr int kGroupStatic = 1, kGroupArm = 2, kGroupCap = 4;

btVector3 Bt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
btTransform Bt(const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.linear());
  return btTransform(btQuaternion(q.x(), q.y(), q.z(), q.w()), Bt(Eigen::Vector3d(t.translation())));
}
Eigen::Isometry3d FromBt(const btTransform& t) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  const btQuaternion q = t.getRotation();
  out.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).toRotationMatrix();
  out.translation() = Eigen::Vector3d(t.getOrigin().x(), t.getOrigin().y(), t.getOrigin().z());
  return out;
}

// The Bullet link frame of a URDF link: at its centre of mass, along the inertia's principal
// axes (Bullet takes a diagonal inertia). Returns the frame in the link frame, and the diagonal.
void PrincipalFrame(const LinkModel& link, Eigen::Isometry3d& com, Eigen::Vector3d& diagonal) {
  const Eigen::Matrix3d r = link.inertial.linear();
  const Eigen::Matrix3d inertia = r * link.inertia * r.transpose();  // in link axes
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(inertia);
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) *= -1.0;
  com = Eigen::Isometry3d::Identity();
  com.linear() = axes;
  com.translation() = link.inertial.translation();
  diagonal = solver.eigenvalues();
  // Tiny or missing inertia makes light joints diverge at 240 Hz; keep a floor.
  for (int i = 0; i < 3; ++i) diagonal[i] = std::max(diagonal[i], 1e-5);
}

constexpr double kMeshMargin = 0.001;  // m

std::unique_ptr<btCollisionShape> MakeShape(const Shape& s,
                                            std::vector<std::unique_ptr<btCollisionShape>>& keep) {
  switch (s.kind) {
    case Shape::Kind::kBox: return std::make_unique<btBoxShape>(Bt(Eigen::Vector3d(s.size * 0.5)));
    case Shape::Kind::kSphere: return std::make_unique<btSphereShape>(s.size.x());
    case Shape::Kind::kCylinder:
      return std::make_unique<btCylinderShapeZ>(btVector3(s.size.x(), s.size.y(), s.size.z() * 0.5));
    case Shape::Kind::kMesh: {
      // Collision with a mesh: its convex hull (concave meshes are hulled too).
      auto hull = std::make_unique<btConvexHullShape>();
      // Each vertex once (a mesh file's triangles repeat their corners).
      std::vector<std::array<float, 3>> points;
      points.reserve(s.mesh->positions.size());
      for (const Eigen::Vector3f& p : s.mesh->positions) points.push_back({p.x(), p.y(), p.z()});
      std::sort(points.begin(), points.end());
      points.erase(std::unique(points.begin(), points.end()), points.end());
      for (const auto& p : points) hull->addPoint(btVector3(p[0], p[1], p[2]), false);
      // Bullet's default margin (CONVEX_DISTANCE_MARGIN, 4 cm) lies outside a hull, unlike a
      // box's or a cylinder's: a mesh link would collide 4 cm before it touches anything (an arm
      // fitted onto the table starts inside it). 1 mm, as Bullet's own URDF importer sets.
      hull->setMargin(kMeshMargin);
      hull->recalcLocalAabb();
      hull->optimizeConvexHull();
      return hull;
    }
  }
  return nullptr;
}

}  // namespace

struct BulletWorld::Impl {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;

  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> objects;  // colliders and static bodies
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::unique_ptr<btMultiBody> arm;
  std::unique_ptr<btMultiBody> button;
  std::unique_ptr<btMotionState> table_motion;
  std::vector<btMultiBodyJointMotor*> motors;  // per RobotModel joint; null for fixed joints
  std::vector<double> max_impulse;             // per joint, N m s or N s per substep
  std::vector<double> reference;               // per joint: the position the motor tracks
  std::vector<double> velocity;                // per joint: the commanded velocity
  std::vector<Drive> drive;                    // per joint (fixed joints: kVelocity, unused)
  std::vector<double> target;                  // per joint: kPosition goal or kEffort effort
  std::vector<double> peak_speed;              // per joint: largest |velocity| since Diverged()
  std::vector<int> at_cap;                     // per joint: control periods in a row at the cap
  int64_t limit_corrections = 0;               // joints put back on their limits (see Step)
  btRigidBody* table = nullptr;
  btCollisionObject* housing = nullptr;
  btCollisionObject* cap = nullptr;
  std::vector<Eigen::Isometry3d> com;          // per RobotModel link: COM frame in link frame

  Shape table_shape, housing_shape, cap_shape;
  mutable bool kinematics_dirty = true;
  mutable btAlignedObjectArray<btQuaternion> scratch_q;
  mutable btAlignedObjectArray<btVector3> scratch_m;

  ~Impl() {
    if (!world) return;
    for (auto& c : constraints) world->removeMultiBodyConstraint(c.get());
    for (auto& o : objects) world->removeCollisionObject(o.get());
    if (arm) world->removeMultiBody(arm.get());
    if (button) world->removeMultiBody(button.get());
  }

  btMultiBodyLinkCollider* AddCollider(btMultiBody* body, int link, const std::vector<Geometry>& geometry,
                                       const Eigen::Isometry3d& com_in_link, int group, int mask) {
    auto compound = std::make_unique<btCompoundShape>();
    for (const Geometry& g : geometry) {
      std::unique_ptr<btCollisionShape> child = MakeShape(g.shape, shapes);
      compound->addChildShape(Bt(com_in_link.inverse() * g.origin), child.get());
      shapes.push_back(std::move(child));
    }
    if (geometry.empty()) {
      // A link with no collision geometry still needs a collider: Bullet leaves the motors and
      // limits of a collider-less link out of the solver's islands. This one touches nothing.
      auto sphere = std::make_unique<btSphereShape>(0.005);
      compound->addChildShape(btTransform::getIdentity(), sphere.get());
      shapes.push_back(std::move(sphere));
      group = 0;
      mask = 0;
    }
    auto collider = std::make_unique<btMultiBodyLinkCollider>(body, link);
    collider->setCollisionShape(compound.get());
    collider->setFriction(0.8);
    collider->setActivationState(DISABLE_DEACTIVATION);
    shapes.push_back(std::move(compound));
    btMultiBodyLinkCollider* raw = collider.get();
    world->addCollisionObject(raw, group, mask);
    objects.push_back(std::move(collider));
    if (link < 0) {
      body->setBaseCollider(raw);
    } else {
      body->getLink(link).m_collider = raw;
    }
    return raw;
  }
};

BulletWorld::BulletWorld(std::shared_ptr<const RobotModel> model, const WorldSpec& spec,
                         const std::vector<double>& q)
    : model_(std::move(model)), spec_(spec), impl_(std::make_unique<Impl>()) {
  const RobotModel& m = *model_;
  Impl& w = *impl_;
  w.world = std::make_unique<btMultiBodyDynamicsWorld>(&w.dispatcher, &w.broadphase, &w.solver,
                                                       &w.config);
  w.world->setGravity(btVector3(0, 0, -spec_.gravity));
  if (m.links.empty()) throw Error("URDF " + m.file.string() + ": no links");
  if (q.size() != m.joints.size()) throw Error("BulletWorld: one position per joint expected");

  // Robot.
  const int n = static_cast<int>(m.joints.size());
  w.com.resize(m.links.size());
  std::vector<Eigen::Vector3d> diag(m.links.size());
  for (size_t i = 0; i < m.links.size(); ++i) PrincipalFrame(m.links[i], w.com[i], diag[i]);
  const LinkModel& root = m.links[0];
  w.arm = std::make_unique<btMultiBody>(n, root.mass, Bt(diag[0]), /*fixedBase=*/true,
                                        /*canSleep=*/false);
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translation() = spec_.base_position;
  w.arm->setBaseWorldTransform(Bt(base * w.com[0]));
  for (int i = 0; i < n; ++i) {
    const JointModel& j = m.joints[i];
    const LinkModel& child = m.links[j.child_link];
    double mass = child.mass;
    if (mass <= 0.0) mass = 1e-3;  // Bullet needs mass on every moving link
    const Eigen::Isometry3d offset_a = w.com[j.parent_link].inverse() * j.origin;
    const Eigen::Isometry3d offset_b = w.com[j.child_link].inverse();
    const Eigen::Quaterniond rot_parent_to_this(offset_b.linear() * offset_a.linear().transpose());
    const btQuaternion rot(rot_parent_to_this.x(), rot_parent_to_this.y(), rot_parent_to_this.z(),
                           rot_parent_to_this.w());
    const btVector3 axis = Bt(Eigen::Vector3d(offset_b.linear() * j.axis));
    const btVector3 parent_to_pivot = Bt(Eigen::Vector3d(offset_a.translation()));
    const btVector3 pivot_to_com = Bt(Eigen::Vector3d(-offset_b.translation()));
    const int parent = j.parent_link - 1;  // Bullet: -1 is the base
    switch (j.kind) {
      case JointKind::kFixed:
        w.arm->setupFixed(i, mass, Bt(diag[j.child_link]), parent, rot, parent_to_pivot, pivot_to_com);
        break;
      case JointKind::kRevolute:
      case JointKind::kContinuous:
        w.arm->setupRevolute(i, mass, Bt(diag[j.child_link]), parent, rot, axis, parent_to_pivot,
                             pivot_to_com, true);
        break;
      case JointKind::kPrismatic:
        w.arm->setupPrismatic(i, mass, Bt(diag[j.child_link]), parent, rot, axis, parent_to_pivot,
                              pivot_to_com, true);
        break;
    }
  }
  w.arm->finalizeMultiDof();
  w.arm->setHasSelfCollision(false);
  w.arm->setLinearDamping(0.0);
  w.arm->setAngularDamping(0.0);
  w.world->addMultiBody(w.arm.get());
  for (int i = 0; i < n; ++i) {
    if (m.joints[i].kind != JointKind::kFixed) w.arm->setJointPos(i, q[i]);
  }

  const int arm_mask = kGroupStatic | kGroupCap;
  w.AddCollider(w.arm.get(), -1, root.collisions, w.com[0], kGroupStatic, kGroupArm);
  for (int i = 0; i < n; ++i) {
    w.AddCollider(w.arm.get(), i, m.links[i + 1].collisions, w.com[i + 1], kGroupArm, arm_mask);
  }

  w.motors.assign(n, nullptr);
  w.max_impulse.assign(n, 0.0);
  w.reference = q;
  w.velocity.assign(n, 0.0);
  w.drive.assign(n, Drive::kVelocity);
  w.target.assign(n, 0.0);
  w.peak_speed.assign(n, 0.0);
  w.at_cap.assign(n, 0);
  w.world->getSolverInfo().m_numIterations = 20;
  // The limits must win over any motor and over gravity on the heaviest arm: Bullet's default
  // cap on a constraint's impulse (100 N s per step) is below what a heavy industrial arm's
  // shoulder needs at 240 Hz.
  double total_mass = 0.0;
  for (const LinkModel& l : m.links) total_mass += std::max(l.mass, 1e-3);
  const double limit_impulse = std::max(100.0, 1e3 * total_mass * spec_.gravity * spec_.substep_s);
  for (int i = 0; i < n; ++i) {
    const JointModel& j = m.joints[i];
    if (j.kind == JointKind::kFixed) continue;
    if (j.mimic_leader >= 0) w.drive[i] = Drive::kMimic;
    const double effort = j.max_effort > 0 ? j.max_effort : 10.0;
    w.max_impulse[i] = effort * spec_.substep_s;
    auto motor = std::make_unique<btMultiBodyJointMotor>(w.arm.get(), i, 0.0, w.max_impulse[i]);
    // The motor never asks for more than the joint's speed limit (pybullet's maxVelocity in
    // position control does the same: btMultiBodyJointMotor::setRhsClamp). Without it the servo's
    // position term asks for 0.2 * error / dt: a link held back by a contact and then let go is
    // snapped toward its reference at up to 48 rad/s per rad of error, which the light gripper
    // (2e-5 kg m^2 about tool_roll) reaches in one step: Bullet's velocity cap (issue 17).
    if (j.max_velocity > 0) motor->setRhsClamp(j.max_velocity);
    w.motors[i] = motor.get();
    w.world->addMultiBodyConstraint(motor.get());
    w.constraints.push_back(std::move(motor));
    if (j.kind != JointKind::kContinuous) {
      auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(w.arm.get(), i, j.lower, j.upper);
      limit->setMaxAppliedImpulse(limit_impulse);
      w.world->addMultiBodyConstraint(limit.get());
      w.constraints.push_back(std::move(limit));
    }
  }
  // Reach: no link's centre of mass can be farther from the base than this.
  for (const JointModel& j : m.joints) {
    reach_ += j.origin.translation().norm();
    if (j.kind == JointKind::kPrismatic) reach_ += std::max(std::fabs(j.lower), std::fabs(j.upper));
  }
  double com_offset = 0.0;
  for (const Eigen::Isometry3d& c : w.com) com_offset = std::max(com_offset, c.translation().norm());
  reach_ += com_offset;

  // Table: a static box whose top is z = 0.
  if (spec_.table) {
    const double thickness = 0.04;
    w.table_shape.kind = Shape::Kind::kBox;
    w.table_shape.size = Eigen::Vector3d(spec_.table_size.x(), spec_.table_size.y(), thickness);
    std::unique_ptr<btCollisionShape> box = MakeShape(w.table_shape, w.shapes);
    w.table_motion = std::make_unique<btDefaultMotionState>(
        btTransform(btQuaternion::getIdentity(),
                    btVector3(spec_.base_position.x(), spec_.base_position.y(), -thickness / 2)));
    btRigidBody::btRigidBodyConstructionInfo info(0.0, w.table_motion.get(), box.get());
    info.m_friction = 0.8;
    auto body = std::make_unique<btRigidBody>(info);
    w.table = body.get();
    w.world->addRigidBody(body.get(), kGroupStatic, kGroupArm);
    w.shapes.push_back(std::move(box));
    w.objects.push_back(std::move(body));
  }

  // Button: a housing fixed to the table and a cap on a prismatic joint with a return spring.
  if (spec_.button.enabled) {
    const ButtonSpec& b = spec_.button;
    const double housing_h = 0.02, cap_h = 0.015, cap_mass = 0.01;
    w.housing_shape.kind = Shape::Kind::kCylinder;
    w.housing_shape.size = Eigen::Vector3d(b.radius * 1.4, b.radius * 1.4, housing_h);
    w.cap_shape.kind = Shape::Kind::kCylinder;
    w.cap_shape.size = Eigen::Vector3d(b.radius, b.radius, cap_h);
    w.button = std::make_unique<btMultiBody>(1, 0.0, btVector3(0, 0, 0), true, false);
    w.button->setBaseWorldTransform(btTransform(
        btQuaternion::getIdentity(), Bt(Eigen::Vector3d(b.position + Eigen::Vector3d(0, 0, housing_h / 2)))));
    const double cap_inertia = cap_mass * (3 * b.radius * b.radius + cap_h * cap_h) / 12;
    w.button->setupPrismatic(0, cap_mass, btVector3(cap_inertia, cap_inertia, cap_inertia), -1,
                             btQuaternion::getIdentity(), btVector3(0, 0, 1),
                             btVector3(0, 0, housing_h / 2), btVector3(0, 0, cap_h / 2), true);
    w.button->finalizeMultiDof();
    w.button->setHasSelfCollision(false);
    w.world->addMultiBody(w.button.get());
    Geometry housing{w.housing_shape, Eigen::Isometry3d::Identity(), {}};
    Geometry cap{w.cap_shape, Eigen::Isometry3d::Identity(), {}};
    w.housing = w.AddCollider(w.button.get(), -1, {housing}, Eigen::Isometry3d::Identity(), kGroupStatic, kGroupArm);
    w.cap = w.AddCollider(w.button.get(), 0, {cap}, Eigen::Isometry3d::Identity(), kGroupCap, kGroupArm);
    auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(w.button.get(), 0, -b.travel, 0.0);
    w.world->addMultiBodyConstraint(limit.get());
    w.constraints.push_back(std::move(limit));
  }

  // Colliders start where the joints are.
  w.arm->updateCollisionObjectWorldTransforms(w.scratch_q, w.scratch_m);
  if (w.button) w.button->updateCollisionObjectWorldTransforms(w.scratch_q, w.scratch_m);
}

BulletWorld::~BulletWorld() = default;

void BulletWorld::SetTargets(const std::vector<double>& targets) {
  Impl& w = *impl_;
  for (size_t i = 0; i < w.velocity.size() && i < targets.size(); ++i) {
    switch (w.drive[i]) {
      case Drive::kVelocity: w.velocity[i] = targets[i]; break;
      case Drive::kPosition:
      case Drive::kEffort: w.target[i] = targets[i]; break;
      case Drive::kMimic: break;
    }
  }
}

void BulletWorld::SetDrive(int joint, Drive drive) {
  Impl& w = *impl_;
  if (w.motors[joint] == nullptr || w.drive[joint] == Drive::kMimic || drive == Drive::kMimic) {
    throw Error("BulletWorld::SetDrive: joint '" + model_->joints[joint].name + "' cannot be driven");
  }
  w.drive[joint] = drive;
  w.velocity[joint] = 0.0;
  w.target[joint] = drive == Drive::kPosition ? w.reference[joint] : 0.0;
  w.motors[joint]->setMaxAppliedImpulse(drive == Drive::kEffort ? 0.0 : w.max_impulse[joint]);
}

void BulletWorld::HoldHere() {
  Impl& w = *impl_;
  for (size_t i = 0; i < w.motors.size(); ++i) {
    if (w.motors[i] == nullptr || w.drive[i] == Drive::kMimic) continue;
    if (w.drive[i] == Drive::kVelocity) {
      w.velocity[i] = 0.0;  // as before issue 19: the reference stays where it is
      continue;
    }
    SetDrive(static_cast<int>(i), Drive::kVelocity);
    double r = w.arm->getJointPos(static_cast<int>(i));
    const JointModel& j = model_->joints[i];
    if (j.kind != JointKind::kContinuous) r = std::clamp(r, j.lower, j.upper);
    w.reference[i] = r;
  }
}

void BulletWorld::Step() {
  Impl& w = *impl_;
  if (w.button) {
    const double pressed = std::max(0.0, -w.button->getJointPos(0));
    w.button->addJointTorque(0, spec_.button.preload + spec_.button.stiffness * pressed);
  }
  // Position gain of the servo, as a fraction of the error corrected per step (pybullet's
  // position control uses the same velocity-level form); the velocity term feeds forward.
  constexpr double kPositionGain = 0.2;
  constexpr double kMaxLeadS = 0.05;  // s of travel at the joint's speed limit
  const double dt = spec_.substep_s;
  for (size_t i = 0; i < w.motors.size(); ++i) {
    if (w.motors[i] == nullptr) continue;
    const JointModel& j = model_->joints[i];
    const bool limited = j.kind != JointKind::kContinuous;
    switch (w.drive[i]) {
      case Drive::kVelocity: {
        double r = w.reference[i] + w.velocity[i] * dt;
        // A velocity servo does not wind up: while a contact holds the joint back, the reference
        // stays within kMaxLeadS of travel of where the joint is, so that once let go the joint
        // answers the command again instead of catching up with a reference seconds ahead.
        const double lead = kMaxLeadS * (j.max_velocity > 0 ? j.max_velocity : 1.0);
        const double q = w.arm->getJointPos(static_cast<int>(i));
        r = std::clamp(r, q - lead, q + lead);
        if (limited) r = std::clamp(r, j.lower, j.upper);
        w.reference[i] = r;
        const bool at_limit = limited && (r <= j.lower || r >= j.upper);
        w.motors[i]->setPositionTarget(r, kPositionGain);
        w.motors[i]->setVelocityTarget(at_limit ? 0.0 : w.velocity[i], 1.0);
        break;
      }
      case Drive::kPosition: {
        // A servo: the reference moves toward the goal at no more than the joint's speed limit.
        const double speed = j.max_velocity > 0 ? j.max_velocity : 1.0;
        double goal = w.target[i];
        if (limited) goal = std::clamp(goal, j.lower, j.upper);
        const double before = w.reference[i];
        const double r = before + std::clamp(goal - before, -speed * dt, speed * dt);
        w.reference[i] = r;
        w.motors[i]->setPositionTarget(r, kPositionGain);
        w.motors[i]->setVelocityTarget((r - before) / dt, 1.0);
        break;
      }
      case Drive::kEffort: {
        const double limit = j.max_effort > 0 ? j.max_effort : 10.0;
        w.arm->addJointTorque(static_cast<int>(i), std::clamp(w.target[i], -limit, limit));
        w.reference[i] = w.arm->getJointPos(static_cast<int>(i));
        break;
      }
      case Drive::kMimic: {
        const int leader = j.mimic_leader;
        double r = j.mimic_multiplier * w.arm->getJointPos(leader) + j.mimic_offset;
        if (limited) r = std::clamp(r, j.lower, j.upper);
        w.reference[i] = r;
        w.motors[i]->setPositionTarget(r, kPositionGain);
        w.motors[i]->setVelocityTarget(j.mimic_multiplier * w.arm->getJointVel(leader), 1.0);
        break;
      }
    }
  }
  w.world->stepSimulation(spec_.substep_s, 0, spec_.substep_s);
  w.kinematics_dirty = true;
  // Bullet's limit constraint stops a joint that runs into its limit, but only after the step
  // that carried it past, and does not push it back (a limp wrist whipped into its stop stays
  // 0.09 rad beyond it). Put such a joint back on its limit: the limits hold.
  constexpr double kOvershoot = 1e-3;  // rad or m tolerated before the joint is put back
  for (size_t i = 0; i < w.motors.size(); ++i) {
    if (w.motors[i] == nullptr) continue;
    const int k = static_cast<int>(i);
    const JointModel& j = model_->joints[i];
    double v = w.arm->getJointVel(k);
    if (j.kind != JointKind::kContinuous) {
      const double q = w.arm->getJointPos(k);
      if (q > j.upper + kOvershoot || q < j.lower - kOvershoot) {
        const bool above = q > j.upper;
        w.arm->setJointPos(k, above ? j.upper : j.lower);
        if (above ? v > 0 : v < 0) w.arm->setJointVel(k, v = 0.0);
        ++w.limit_corrections;
      }
    }
    w.peak_speed[i] = std::max(w.peak_speed[i], std::fabs(v));
  }
}

namespace {
std::string Fixed(double x, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, x);
  return buffer;
}
}  // namespace

std::string BulletWorld::Diverged() {
  Impl& w = *impl_;
  std::vector<double> peak(w.peak_speed.size(), 0.0);
  peak.swap(w.peak_speed);
  const RobotModel& m = *model_;
  const double cap = w.arm->getMaxCoordinateVelocity();
  for (size_t i = 0; i < m.joints.size(); ++i) {
    const JointModel& j = m.joints[i];
    if (j.kind == JointKind::kFixed) continue;
    const int k = static_cast<int>(i);
    const double q = w.arm->getJointPos(k), v = w.arm->getJointVel(k);
    const std::string joint = "joint '" + j.name + "'";
    const bool prismatic = j.kind == JointKind::kPrismatic;
    const char* unit = prismatic ? " m" : " rad";
    if (!std::isfinite(q) || !std::isfinite(v)) {
      return joint + ": position " + Fixed(q, 3) + ", velocity " + Fixed(v, 3) + " (not finite)";
    }
    // What the joint was asked to do, as a speed.
    double asked = 0.0;
    if (w.drive[i] == Drive::kVelocity) asked = std::fabs(w.velocity[i]);
    if (w.drive[i] == Drive::kPosition) asked = j.max_velocity;
    // A contact can whip a light link to the cap for a moment (the gripper striking the table);
    // a simulation that has diverged stays there: kCapPeriods control periods in a row.
    constexpr int kCapPeriods = 5;
    const bool capped = std::fabs(v) >= 0.95 * cap && asked < 0.5 * cap;
    w.at_cap[i] = capped ? w.at_cap[i] + 1 : 0;
    if (w.at_cap[i] >= kCapPeriods) {
      return joint + " moves at " + Fixed(v, 1) + (prismatic ? " m/s" : " rad/s") +
             ", at Bullet's velocity cap (" + Fixed(cap, 0) + ") for " + std::to_string(kCapPeriods) +
             " control periods, under a command of " +
             Fixed(asked, 2) + (prismatic ? " m/s" : " rad/s");
    }
    if (j.kind != JointKind::kContinuous) {
      // Bullet's limit acts once a joint is past it: a joint that hits its limit at speed v
      // overshoots by up to v * dt before it is pushed back (v: the fastest since the last check).
      const double speed = std::max(std::fabs(v), peak[i]);
      const double margin = (prismatic ? kLimitMarginPrismatic : kLimitMargin) + 1.5 * speed * spec_.substep_s;
      if (q > j.upper + margin || q < j.lower - margin) {
        const bool above = q > j.upper;
        return joint + " is at " + Fixed(q, 3) + unit + ", past its " + (above ? "upper" : "lower") +
               " limit " + Fixed(above ? j.upper : j.lower, 3) + unit + " by more than " +
               Fixed(margin, 3) + unit;
      }
    }
  }
  const btVector3 base = w.arm->getBaseWorldTransform().getOrigin();
  for (size_t i = 0; i < m.joints.size(); ++i) {
    const btMultiBodyLinkCollider* c = w.arm->getLink(static_cast<int>(i)).m_collider;
    if (c == nullptr) continue;
    const btVector3 p = c->getWorldTransform().getOrigin();
    const double d = (p - base).length();
    if (!std::isfinite(d) || d > reach_ + 0.5) {
      return "link '" + m.links[i + 1].name + "' is " + Fixed(d, 2) + " m from the base, farther than the arm reaches (" +
             Fixed(reach_, 2) + " m)";
    }
  }
  return "";
}

std::vector<Contact> BulletWorld::Contacts(double min_depth) {
  Impl& w = *impl_;
  w.world->performDiscreteCollisionDetection();
  std::vector<Contact> out;
  btDispatcher* dispatcher = w.world->getDispatcher();
  const auto name = [&](const btCollisionObject* o, std::string& link) -> std::string {
    if (o == w.table) return "the table";
    if (o == w.housing) return "the button's housing";
    if (o == w.cap) return "the button's cap";
    const btMultiBodyLinkCollider* c = btMultiBodyLinkCollider::upcast(o);
    if (c != nullptr && c->m_multiBody == w.arm.get()) link = model_->links[c->m_link + 1].name;
    return "";
  };
  for (int k = 0; k < dispatcher->getNumManifolds(); ++k) {
    const btPersistentManifold* manifold = dispatcher->getManifoldByIndexInternal(k);
    std::string link_a, link_b;
    const std::string a = name(manifold->getBody0(), link_a), b = name(manifold->getBody1(), link_b);
    const std::string link = link_a.empty() ? link_b : link_a;
    const std::string other = a.empty() ? b : a;
    if (link.empty() || other.empty()) continue;
    double depth = 0.0;
    for (int p = 0; p < manifold->getNumContacts(); ++p) {
      depth = std::max(depth, -double(manifold->getContactPoint(p).getDistance()));
    }
    if (depth > min_depth) out.push_back({link, other, depth});
  }
  return out;
}

int64_t BulletWorld::limit_corrections() const { return impl_->limit_corrections; }

double BulletWorld::JointPosition(int joint) const {
  return model_->joints[joint].kind == JointKind::kFixed ? 0.0 : impl_->arm->getJointPos(joint);
}

double BulletWorld::JointVelocity(int joint) const {
  return model_->joints[joint].kind == JointKind::kFixed ? 0.0 : impl_->arm->getJointVel(joint);
}

Eigen::Isometry3d BulletWorld::LinkPose(int link) const {
  Impl& w = *impl_;
  if (link == 0) return FromBt(w.arm->getBaseWorldTransform()) * w.com[0].inverse();
  if (w.kinematics_dirty) {
    w.arm->forwardKinematics(w.scratch_q, w.scratch_m);
    w.kinematics_dirty = false;
  }
  return FromBt(w.arm->getLink(link - 1).m_cachedWorldTransform) * w.com[link].inverse();
}

double BulletWorld::ButtonTravel() const {
  return impl_->button ? std::max(0.0, -impl_->button->getJointPos(0)) : 0.0;
}

bool BulletWorld::ButtonPressed() const {
  return impl_->button && ButtonTravel() >= spec_.button.press_fraction * spec_.button.travel;
}

void BulletWorld::AppendVisuals(std::vector<Visual>& out) const {
  const Impl& w = *impl_;
  for (size_t l = 0; l < model_->links.size(); ++l) {
    const Eigen::Isometry3d pose = LinkPose(static_cast<int>(l));
    for (const Geometry& g : model_->links[l].visuals) out.push_back({&g.shape, pose * g.origin, g.rgba});
  }
  if (spec_.table) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(spec_.base_position.x(), spec_.base_position.y(), -0.02);
    out.push_back({&w.table_shape, t, Eigen::Vector4f(0.40f, 0.44f, 0.50f, 1.0f)});  // slate: apart from skin
  }
  if (w.button) {
    const double housing_h = 0.02, cap_h = 0.015;
    Eigen::Isometry3d h = Eigen::Isometry3d::Identity();
    h.translation() = spec_.button.position + Eigen::Vector3d(0, 0, housing_h / 2);
    out.push_back({&w.housing_shape, h, Eigen::Vector4f(0.15f, 0.15f, 0.17f, 1.0f)});
    Eigen::Isometry3d c = h;
    c.translation().z() += housing_h / 2 + cap_h / 2 - ButtonTravel();
    const Eigen::Vector4f red(0.85f, 0.08f, 0.08f, 1.0f), green(0.1f, 0.8f, 0.2f, 1.0f);
    out.push_back({&w.cap_shape, c, ButtonPressed() ? green : red});
  }
}

}  // namespace mimic::sim
