#include "terrain/foxglove_wire/wire_views.h"

#include "terrain/service/service_status.h"

namespace terrain {
namespace foxglove_wire {

namespace fb = foxglove_bridge;

std::string PlanStatusName(msg::plan::PlanStatus status) {
  switch (status) {
    case msg::plan::PLAN_OK: return "ok";
    case msg::plan::PLAN_NO_PATH: return "no_path";
    case msg::plan::PLAN_TIMEOUT: return "timeout";
    case msg::plan::PLAN_CANCELLED: return "cancelled";
    case msg::plan::PLAN_INVALID_REQUEST: return "invalid_request";
    case msg::plan::PLAN_IN_PROGRESS: return "in_progress";
  }
  return "unknown";
}

fb::PlanView ToPlanView(const msg::plan::PlanResult& r) {
  fb::PlanView v;
  v.request_id = r.request_id().to_string();
  v.status = PlanStatusName(r.status());
  v.message = r.message();
  v.revision = r.revision();
  v.length_m = r.statistics().length_m();
  for (const auto& p : r.coarse_path()) v.coarse_path.emplace_back(p.x(), p.y());
  for (const auto& s : r.states()) {
    fb::PlanView::State st;
    for (int i = 0; i < 6; ++i) {
      st.body[i] = s.body()[i];
      st.feet[i] = Eigen::Vector3d(s.feet()[i].x(), s.feet()[i].y(), s.feet()[i].z());
      st.support[i] = s.support()[i];
    }
    v.states.push_back(st);
  }
  return v;
}

Eigen::Isometry3d ToIsometry(const msg::common::Pose3& pose) {
  const auto& q = pose.orientation();
  const auto& p = pose.position();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
  return t;
}

fb::HeartbeatView ToHeartbeatView(const msg::system::Heartbeat& m) {
  fb::HeartbeatView v;
  v.instance_id = m.instance_id();
  v.service = m.service();
  v.host = m.host();
  v.pid = m.pid();
  v.state = service::ServiceStateName(m.state());
  v.last_error = m.last_error();
  return v;
}

}  // namespace foxglove_wire
}  // namespace terrain
