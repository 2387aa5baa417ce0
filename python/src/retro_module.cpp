// The extension module behind the Python package `retro` (python/retro/__init__.py wraps it). Each function
// calls the one implementation the `retro` command uses (host_tools/include/retro_tools, the model in
// firmware_core); this file only converts arguments and results. Errors: ValueError for bad input and
// RuntimeError for a failed run, with the message the command prints after its "retro <command>: " prefix.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "retro/model/arm_model.hpp"
#include "retro_tools/arm_report.hpp"
#include "retro_tools/batch_run.hpp"
#include "retro_tools/catch_adjust.hpp"
#include "retro_tools/catch_jobs.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/plan_solve.hpp"
#include "retro_tools/sweep_table.hpp"
#include "retro_tools/throw_summary_json.hpp"
#include "retro_tools/trace_csv.hpp"
#include "retro_tools/view_page.hpp"

namespace py = pybind11;
using retro::model::JointVec;
using retro::model::kJoints;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

[[noreturn]] void bad_input(const std::string& message) { throw py::value_error(message); }

// A numpy array (or anything numpy converts) of exactly n finite numbers; the message names the argument.
std::vector<double> finite_vector(const py::handle& obj, std::size_t n, const char* name) {
  if (obj.is_none()) bad_input(std::string(name) + ": expected " + std::to_string(n) + " numbers, got None");
  Array a;
  try {
    a = Array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) bad_input(std::string(name) + ": expected " + std::to_string(n) + " numbers, got an object numpy cannot read as floats");
  if (a.ndim() != 1 || static_cast<std::size_t>(a.size()) != n) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += std::to_string(a.shape(i)) + (a.ndim() == 1 ? "," : i + 1 < a.ndim() ? ", " : "");
    shape += ")";
    bad_input(std::string(name) + ": expected shape (" + std::to_string(n) + ",), got shape " + shape);
  }
  std::vector<double> v(a.data(), a.data() + n);
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) bad_input(std::string(name) + ": element " + std::to_string(i + 1) + " is not finite");
  return v;
}

JointVec<double> joints(const py::handle& obj, const char* name) {
  const auto v = finite_vector(obj, kJoints, name);
  return Eigen::Map<const JointVec<double>>(v.data());
}

template <typename M>
py::array_t<double> to_numpy(const M& m) {
  if (m.cols() == 1) {
    py::array_t<double> a(static_cast<py::ssize_t>(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) a.mutable_at(i) = m(i);
    return a;
  }
  py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) a.mutable_at(r, c) = m(r, c);
  return a;
}

py::object json_to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

std::optional<retro::control::Method> method_or_default(const std::string& name, const retro::tools::CatchConfig& cfg) {
  if (name.empty()) return cfg.controller.method;
  return retro::tools::parse_method(name);
}

std::string unknown_method(const std::string& name) {
  return "--method: unknown method '" + name +
         "' (oracle, multi_run_ddp, warm_start_mpc, retro_paper, retro_sensitivity)";
}

// The configuration: the built-in defaults, then a config file, then config text (either may be empty).
retro::tools::CatchConfig load_config(const std::string& config_path, const std::string& config_text) {
  retro::tools::CatchConfig cfg = retro::tools::default_catch_config();
  std::string err;
  if (!config_path.empty()) err = retro::tools::load_catch_config(config_path, cfg);
  if (err.empty() && !config_text.empty()) err = retro::tools::parse_catch_config(config_text, "config_text", cfg);
  if (!err.empty()) bad_input(err);
  return cfg;
}

// The rows as one (N, C) float array in the order of trace_columns(true, true).
py::array_t<double> trace_array(const std::vector<retro::tools::TraceRow>& rows) {
  const std::size_t c = retro::tools::trace_columns(true, true).size();
  py::array_t<double> a({static_cast<py::ssize_t>(rows.size()), static_cast<py::ssize_t>(c)});
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::vector<double> v = retro::tools::trace_row_values(rows[i]);
    for (std::size_t k = 0; k < c; ++k) a.mutable_at(static_cast<py::ssize_t>(i), static_cast<py::ssize_t>(k)) = v[k];
  }
  return a;
}

// The plan paths of the rows that carry one (TraceRow::plan_tcp): [(t_s, (K, 3) array)].
py::list plan_paths(const std::vector<retro::tools::TraceRow>& rows) {
  py::list out;
  for (const auto& r : rows) {
    if (r.plan_tcp.empty()) continue;
    py::array_t<double> a({static_cast<py::ssize_t>(r.plan_tcp.size()), static_cast<py::ssize_t>(3)});
    for (std::size_t k = 0; k < r.plan_tcp.size(); ++k)
      for (int i = 0; i < 3; ++i) a.mutable_at(static_cast<py::ssize_t>(k), i) = r.plan_tcp[k](i);
    out.append(py::make_tuple(r.t_s, a));
  }
  return out;
}

py::dict meta_dict(const retro::tools::TraceMeta& m) {
  py::dict d;
  d["present"] = m.present;
  d["method"] = m.method;
  d["scenario"] = m.scenario.name;
  d["seed"] = m.scenario.seed;
  d["duration_s"] = m.scenario.duration_s;
  d["config_text"] = m.config_text;
  return d;
}

// run_catch: one throw of a `retro sim` invocation (scenario file or the default throw), optionally traced.
py::tuple run_catch(const std::string& scenario_path, const std::string& config_path, const std::string& config_text,
                    const std::string& method_name, std::optional<std::uint64_t> seed, std::size_t throw_index,
                    bool want_trace, const std::string& trace_path, const std::string& view_path) {
  retro::tools::CatchConfig cfg = load_config(config_path, config_text);
  const auto method = method_or_default(method_name, cfg);
  if (!method) bad_input(unknown_method(method_name));
  std::vector<retro::tools::CatchJob> jobs;
  if (const std::string err = retro::tools::catch_jobs(scenario_path, 0, seed, cfg, jobs); !err.empty()) bad_input(err);
  if (throw_index >= jobs.size())
    bad_input("--trace-throw " + std::to_string(throw_index) + ": there are only " + std::to_string(jobs.size()) +
              " throws");
  const retro::tools::CatchJob& job = jobs[throw_index];
  std::vector<retro::tools::TraceRow> trace;
  const bool record = want_trace || !trace_path.empty() || !view_path.empty();
  retro::tools::ThrowSummary s;
  {
    py::gil_scoped_release release;
    s = retro::tools::run_catch(cfg, job.ball_throw, job.seed, *method, job.name, record ? &trace : nullptr);
  }
  if (s.status.rfind("invalid_argument", 0) == 0) bad_input(job.name + ": " + s.status);
  if (record) {
    // the meta's config: the text when given, else the file's text (what `retro replay` re-reads)
    std::string meta_config = config_text;
    if (meta_config.empty() && !config_path.empty()) {
      std::ifstream f(config_path);
      std::stringstream ss;
      ss << f.rdbuf();
      meta_config = ss.str();
    }
    const retro::tools::TraceMeta meta =
        retro::tools::make_trace_meta(cfg, job.ball_throw, job.seed, *method, job.name, meta_config);
    if (!trace_path.empty())
      if (const std::string err = retro::tools::write_trace_csv(trace_path, trace, &meta); !err.empty())
        throw std::runtime_error("--trace: " + err);
    if (!view_path.empty())
      if (const std::string err = retro::tools::write_view_page(view_path, trace, meta, {}); !err.empty())
        throw std::runtime_error("--view: " + err);
  }
  py::object arr = want_trace ? py::object(trace_array(trace)) : py::object(py::none());
  py::object plans = want_trace ? py::object(plan_paths(trace)) : py::object(py::none());
  return py::make_tuple(json_to_python(retro::tools::throw_summary_json(s)), arr, plans);
}

py::tuple read_trace(const std::string& path) {
  std::vector<retro::tools::TraceRow> rows;
  retro::tools::TraceMeta meta;
  if (const std::string err = retro::tools::read_trace_csv(path, rows, meta); !err.empty()) bad_input(err);
  return py::make_tuple(trace_array(rows), meta_dict(meta), plan_paths(rows));
}

void view(const std::string& trace_path, const std::string& output, int stride, const std::string& title) {
  std::vector<retro::tools::TraceRow> rows;
  retro::tools::TraceMeta meta;
  std::string err = retro::tools::read_trace_csv(trace_path, rows, meta);
  if (err.empty()) {
    retro::tools::ViewOptions o;
    o.stride_ticks = stride;
    o.title = title;
    err = retro::tools::write_view_page(output, rows, meta, o);
  }
  if (!err.empty()) bad_input(err);
}

// sweep: the randomized throws of `retro sim --random N --seed S` x methods x parameter points (each point a
// {"dotted.config.key": value} set through the config parser, as `retro sweep` sets its grid), in the job
// order of `retro sweep` (point, then throw, then method), with the regret filled as there.
py::list sweep(const std::string& config_path, const std::string& config_text, int throws, std::optional<std::uint64_t> seed,
               const std::vector<std::string>& method_names, const std::vector<std::map<std::string, double>>& points,
               unsigned jobs) {
  if (throws < 1) bad_input("--throws: expected at least 1, got " + std::to_string(throws));
  if (jobs < 1) bad_input("--jobs: expected at least 1, got " + std::to_string(jobs));
  const retro::tools::CatchConfig base = load_config(config_path, config_text);
  std::vector<retro::control::Method> methods;
  for (const auto& name : method_names) {
    const auto m = retro::tools::parse_method(name);
    if (!m) bad_input(unknown_method(name).replace(0, 8, "--methods"));
    methods.push_back(*m);
  }
  if (methods.empty()) bad_input("--methods: expected at least one method");
  std::vector<retro::tools::CatchConfig> cfgs;
  for (const auto& point : points) {
    retro::tools::CatchConfig c = base;
    for (const auto& [key, value] : point)
      if (const std::string err = retro::tools::set_config_number(key, key, value, c); !err.empty()) bad_input(err);
    cfgs.push_back(c);
  }
  if (cfgs.empty()) cfgs.push_back(base);
  const std::uint64_t base_seed = seed.value_or(base.seed);
  const auto throw_list = retro::tools::random_throws(base, base_seed, throws);
  std::vector<retro::tools::BatchJob> batch;
  std::vector<retro::tools::SweepRow> rows;
  for (std::uint32_t p = 0; p < cfgs.size(); ++p)
    for (std::uint32_t t = 0; t < throw_list.size(); ++t)
      for (const auto m : methods) {
        batch.push_back({&cfgs[p], throw_list[t], base_seed + t, m, "random#" + std::to_string(t)});
        retro::tools::SweepRow r;
        r.job = rows.size();
        r.point = p;
        r.throw_index = t;
        r.seed = base_seed + t;
        r.kl_threshold = cfgs[p].controller.kl_threshold;
        r.eta = cfgs[p].planner.paper.eta;
        r.noise_std_m = cfgs[p].sim.camera.noise_std_m;
        r.horizon_steps = cfgs[p].horizon_steps;
        rows.push_back(r);
      }
  std::vector<retro::tools::ThrowSummary> out;
  std::string err;
  {
    py::gil_scoped_release release;
    err = retro::tools::run_batch(batch, jobs, out);
  }
  if (!err.empty()) throw std::runtime_error(err);
  for (std::size_t k = 0; k < rows.size(); ++k) rows[k].summary = out[k];
  retro::tools::fill_regret(rows);
  py::list records;
  for (const auto& r : rows) {
    nlohmann::json j = retro::tools::throw_summary_json(r.summary);
    j["job"] = r.job;
    j["point"] = r.point;
    j["throw"] = r.throw_index;
    j["seed"] = r.seed;
    j["kl_threshold"] = r.kl_threshold;
    j["eta"] = r.eta;
    j["noise_std_m"] = r.noise_std_m;
    j["horizon_steps"] = r.horizon_steps;
    records.append(json_to_python(j));
  }
  return records;
}

// model: the arm model at (q, qd, tau or qdd) on numpy arrays.
py::dict arm_model(const py::object& q_obj, const py::object& qd_obj, const py::object& tau_obj, const py::object& qdd_obj) {
  const JointVec<double> q = joints(q_obj, "q");
  const JointVec<double> qd = qd_obj.is_none() ? JointVec<double>::Zero() : joints(qd_obj, "qd");
  const JointVec<double> tau = tau_obj.is_none() ? JointVec<double>::Zero() : joints(tau_obj, "tau");
  const JointVec<double> qdd_in = qdd_obj.is_none() ? JointVec<double>::Zero() : joints(qdd_obj, "qdd");
  retro::tools::ArmReport r;
  if (!retro::tools::arm_report(q, qd, tau, qdd_in, r)) throw std::runtime_error("the model rejected the input");
  constexpr int kFrames = retro::model::kFrames;
  py::array_t<double> fp({kFrames, 3}), fr({kFrames, 3, 3});
  for (int k = 0; k < kFrames; ++k)
    for (int i = 0; i < 3; ++i) {
      fp.mutable_at(k, i) = r.frame_position[static_cast<std::size_t>(k)](i);
      for (int j = 0; j < 3; ++j) fr.mutable_at(k, i, j) = r.frame_rotation[static_cast<std::size_t>(k)](i, j);
    }
  py::dict d;
  d["tcp_position"] = to_numpy(r.tcp_position);
  d["tcp_rotation"] = to_numpy(r.tcp_rotation);
  d["frame_positions"] = fp;
  d["frame_rotations"] = fr;
  d["jacobian"] = to_numpy(r.jacobian);
  d["jacobian_dot_qd"] = to_numpy(r.jacobian_dot_qd);
  d["mass_matrix"] = to_numpy(r.mass_matrix);
  d["gravity"] = to_numpy(r.gravity);
  d["coriolis"] = to_numpy(r.coriolis);
  d["qdd"] = to_numpy(r.qdd);
  d["rnea_tau"] = to_numpy(r.rnea_tau);
  d["friction"] = to_numpy(r.friction);
  d["dtau_dq"] = to_numpy(r.dtau_dq);
  d["dtau_dqd"] = to_numpy(r.dtau_dqd);
  d["dqdd_dq"] = to_numpy(r.dqdd_dq);
  d["dqdd_dqd"] = to_numpy(r.dqdd_dqd);
  d["dqdd_dtau"] = to_numpy(r.dqdd_dtau);
  return d;
}

py::object plan(const std::string& form, const py::object& target, double horizon_s, const py::object& start,
                const py::object& warm_from, int steps) {
  retro::tools::PlanRequest r;
  r.form = form;
  r.horizon_s = horizon_s;
  r.steps = steps;
  // shapes and finiteness are checked by solve_plan with the command's messages
  auto list = [](const py::object& o, const char* name) {
    if (o.is_none()) return std::vector<double>{};
    Array a;
    try {
      a = Array::ensure(o);
    } catch (const py::error_already_set&) {
    }
    if (!a || a.ndim() != 1) bad_input(std::string(name) + " needs a flat list of numbers");
    return std::vector<double>(a.data(), a.data() + a.size());
  };
  r.target = list(target, "--target");
  r.from = list(start, "--from");
  r.warm_from = list(warm_from, "--warm-from");
  nlohmann::json out;
  std::string error;
  int code = 0;
  {
    py::gil_scoped_release release;
    code = retro::tools::solve_plan(r, out, error);
  }
  if (code == 1) bad_input(error);
  return json_to_python(out);
}

// adjust: one catch plan to a prior intercept belief and one RETRO adjustment for a shifted posterior.
py::object adjust(const py::object& target, const py::object& shifted_target, const py::object& ball_velocity,
                  double horizon_s, double sigma_m, double shifted_sigma_m, double now_s, const std::string& method,
                  const py::object& start, const std::string& config_path, const std::string& config_text) {
  const retro::tools::CatchConfig cfg = load_config(config_path, config_text);
  retro::tools::CatchAdjustRequest r;
  auto list = [](const py::object& o, std::size_t n, const char* name) {
    return o.is_none() ? std::vector<double>{} : finite_vector(o, n, name);
  };
  r.target = finite_vector(target, 3, "target");
  r.shifted_target = finite_vector(shifted_target, 3, "shifted_target");
  r.ball_velocity = list(ball_velocity, 3, "ball_velocity");
  r.from = list(start, 7, "start");
  r.horizon_s = horizon_s;
  r.sigma_m = sigma_m;
  r.shifted_sigma_m = shifted_sigma_m;
  r.now_s = now_s;
  r.method = method;
  nlohmann::json out;
  std::string error;
  int code = 0;
  {
    py::gil_scoped_release release;
    code = retro::tools::plan_and_adjust(cfg, r, out, error);
  }
  if (code == 1) bad_input(error);
  return json_to_python(out);
}

}  // namespace

PYBIND11_MODULE(_retro, m) {
  m.doc() = "retro's extension module; use the package `retro` (docs/howto-python.md)";
  m.def("run_catch", &run_catch, py::arg("scenario_path"), py::arg("config_path"), py::arg("config_text"),
        py::arg("method"), py::arg("seed"), py::arg("throw_index"), py::arg("trace"), py::arg("trace_path"),
        py::arg("view_path"));
  m.def("read_trace", &read_trace, py::arg("path"));
  m.def("view", &view, py::arg("trace_path"), py::arg("output"), py::arg("stride"), py::arg("title"));
  m.def("sweep", &sweep, py::arg("config_path"), py::arg("config_text"), py::arg("throws"), py::arg("seed"),
        py::arg("methods"), py::arg("points"), py::arg("jobs"));
  m.def("model", &arm_model, py::arg("q"), py::arg("qd"), py::arg("tau"), py::arg("qdd"));
  m.def("plan", &plan, py::arg("form"), py::arg("target"), py::arg("horizon_s"), py::arg("start"),
        py::arg("warm_from"), py::arg("steps"));
  m.def("adjust", &adjust, py::arg("target"), py::arg("shifted_target"), py::arg("ball_velocity"),
        py::arg("horizon_s"), py::arg("sigma_m"), py::arg("shifted_sigma_m"), py::arg("now_s"), py::arg("method"),
        py::arg("start"), py::arg("config_path"), py::arg("config_text"));
  m.def("trace_columns", [] { return retro::tools::trace_columns(true, true); });
}
