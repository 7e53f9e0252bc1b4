#pragma once
// plan.json and trajectory.csv: the planner's outputs (schema: docs/plan-schema.md).
#include <nlohmann/json.hpp>
#include <string>

#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/post/program.hpp"

namespace cleanpath {

struct PlanJsonOptions {
  bool timestamp = true;  ///< include "created" (UTC) and the stages' wall times; off for byte-identical reruns
  std::string version;    ///< cleanpath version string
  bool force = false;     ///< --force: programs written although the gate failed ("verdict": "forced")
  const Program* program = nullptr;  ///< the program built from this plan, when there is one ("turns")
};

/// The whole plan as JSON (docs/plan-schema.md). Deterministic apart from "created".
nlohmann::json plan_to_json(const JobResult& result, const JobConfig& job, const PlanJsonOptions& options = {});

/// One target a row, robot frame: index,kind,layer,region,slice,x,y,z,qw,qx,qy,qz,speed_mm_s,laser,
/// fine,dwell_s (mm, mm/s, s).
std::string trajectory_csv(const JobResult& result);

}  // namespace cleanpath
