#include "cli/sweep.h"

#include <time.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <set>
#include <toml++/toml.h>

#include "cli/train.h"
#include "core/cluster.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/serial.h"
#include "core/timer.h"

namespace superl {

namespace {

constexpr int kTagAsk = 21, kTagGive = 22;
enum RunStatus : int32_t { kFinished = 0, kFailed = 1, kStopped = 2 };

const char* const kKeys[] = {"id", "task", "algo", "seed", "episodes", "steps", "scene", "set",
                             "threads"};

std::string known_keys() {
  std::string s;
  for (const char* k : kKeys) s += (s.empty() ? "" : ", ") + std::string(k);
  return s;
}

// the run folder inside `parent` (one run per parent): its newest by name, or ""
std::string run_folder(const std::string& parent) {
  if (!is_directory(parent)) return "";
  std::string last;
  for (const std::string& name : list_folder(parent))
    if (is_directory(parent + "/" + name)) last = parent + "/" + name;
  return last;
}

bool finished(const std::string& out, const PlannedRun& r) {
  const std::string folder = run_folder(out + "/" + r.id);
  return !folder.empty() && path_exists(folder + "/summary.json");
}

// `superl train` on the run's flags, in this process: a new run, or the stopped one resumed
std::pair<RunStatus, std::string> train_run(const std::string& out, const PlannedRun& r) {
  const std::string parent = out + "/" + r.id;
  std::vector<std::string> args;
  if (r.episodes > 0) args.insert(args.end(), {"--episodes", std::to_string(r.episodes)});
  if (r.steps > 0) args.insert(args.end(), {"--steps", std::to_string(r.steps)});
  args.insert(args.end(), {"--threads", std::to_string(r.threads), "--no-lcm", "--quiet"});
  const std::string folder = run_folder(parent);
  if (!folder.empty()) {
    args.insert(args.end(), {"--resume", folder});
  } else {
    args.insert(args.end(), {"--task", r.task, "--algo", r.algo, "--seed", std::to_string(r.seed),
                             "--out", parent});
    if (!r.scene.empty()) args.insert(args.end(), {"--scene", r.scene});
    for (const std::string& s : r.sets) args.insert(args.end(), {"--set", s});
  }
  try {
    CLI::App app;
    TrainFlags f;
    add_train_flags(&app, f);
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    try {
      app.parse(reversed);
    } catch (const CLI::ParseError& e) {
      throw UsageError(e.what());
    }
    TrainOptions opt = train_options(f);
    opt.stop = stop_on_signals();
    const TrainResult res = train(opt);
    if (res.interrupted) return {kStopped, "stopped at episode " + std::to_string(res.episodes)};
    return {kFinished, ""};
  } catch (const std::exception& e) {
    return {kFailed, e.what()};
  }
}

std::string elapsed(double s) {
  const int t = static_cast<int>(s);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%dm%02ds", t / 60, t % 60);
  return buf;
}

}  // namespace

Plan read_plan(const std::string& path) {
  toml::table root;
  try {
    root = toml::parse(read_file(path, size_t(1) << 24, "plan"), path);
  } catch (const toml::parse_error& e) {
    throw UsageError("plan " + path + ":" + std::to_string(e.source().begin.line) + ":" +
                     std::to_string(e.source().begin.column) + ": " +
                     std::string(e.description()));
  }
  Plan plan;
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k == "out") {
      const auto* v = node.as_string();
      if (!v) throw UsageError("plan " + path + ": 'out' must be a string");
      plan.out = v->get();
    } else if (k != "run") {
      throw UsageError("plan " + path + ": unknown key '" + k + "' (known: out, run)");
    }
  }
  const toml::array* runs = root["run"].as_array();
  if (root.contains("run") && !runs)
    throw UsageError("plan " + path + ": 'run' must be an array of tables ([[run]])");
  std::set<std::string> seen;
  for (size_t i = 0; runs && i < runs->size(); ++i) {
    const std::string name = "plan " + path + ": run " + std::to_string(i + 1);
    const toml::table* t = (*runs)[i].as_table();
    if (!t) throw UsageError(name + " is not a table");
    PlannedRun r;
    bool has_id = false, has_task = false, has_algo = false, has_seed = false;
    for (const auto& [key, node] : *t) {
      const std::string k(key.str());
      auto str = [&](std::string* to) {
        const auto* v = node.as_string();
        if (!v) throw UsageError(name + ": '" + k + "' must be a string");
        *to = v->get();
      };
      auto num = [&](long lo, long hi) {
        const auto* v = node.as_integer();
        if (!v || v->get() < lo || v->get() > hi)
          throw UsageError(name + ": '" + k + "' must be an integer in [" + std::to_string(lo) +
                           ", " + std::to_string(hi) + "]");
        return static_cast<long>(v->get());
      };
      if (k == "id") str(&r.id), has_id = true;
      else if (k == "task") str(&r.task), has_task = true;
      else if (k == "algo") str(&r.algo), has_algo = true;
      else if (k == "scene") str(&r.scene);
      else if (k == "seed") r.seed = static_cast<int>(num(0, 2147483647)), has_seed = true;
      else if (k == "episodes") r.episodes = static_cast<int>(num(1, 100000000));
      else if (k == "steps") r.steps = num(1, 2000000000);
      else if (k == "threads") r.threads = static_cast<int>(num(1, 4096));
      else if (k == "set") {
        const toml::array* a = node.as_array();
        if (!a) throw UsageError(name + ": 'set' must be a list of \"key=value\" strings");
        for (const auto& s : *a) {
          const auto* v = s.as_string();
          if (!v) throw UsageError(name + ": 'set' must be a list of \"key=value\" strings");
          r.sets.push_back(v->get());
        }
      } else {
        throw UsageError(name + ": unknown key '" + k + "' (known: " + known_keys() + ")");
      }
    }
    for (auto [has, what] : {std::pair{has_id, "id"}, {has_task, "task"}, {has_algo, "algo"},
                             {has_seed, "seed"}})
      if (!has) throw UsageError(name + " lacks '" + what + "'");
    if (!seen.insert(r.id).second)
      throw UsageError(name + ": id '" + r.id + "' is used twice");
    if (r.id.empty() || r.id[0] == '/' || ("/" + r.id + "/").find("/../") != std::string::npos)
      throw UsageError(name + ": id '" + r.id + "' must stay inside the sweep's folder");
    plan.runs.push_back(r);
  }
  return plan;
}

int run_sweep(const std::string& plan_path, const std::string& out_flag) {
  const Plan plan = read_plan(plan_path);
  const std::string out = out_flag.empty() ? plan.out : out_flag;
  const int n = static_cast<int>(plan.runs.size());
  std::vector<int> todo;
  int done = 0;
  for (int i = 0; i < n; ++i) {
    if (finished(out, plan.runs[i])) ++done;
    else todo.push_back(i);
  }
  const int ranks = cluster::size();
  const std::atomic<int>* stop = stop_on_signals();
  int failures = 0, stopped = 0, running = 0;
  Timer wall;
  auto line = [&] {
    std::fprintf(stderr, "sweep: %d/%d done, %d running, %d failed, %s\n", done, n, running,
                 failures, elapsed(wall.seconds()).c_str());
  };
  auto result = [&](int index, RunStatus status, const std::string& message) {
    if (status == kFinished) ++done;
    else if (status == kStopped) ++stopped;
    else {
      ++failures;
      std::fprintf(stderr, "sweep: %s failed: %s\n", plan.runs[index].id.c_str(),
                   message.c_str());
    }
  };
  if (ranks == 1) {
    line();
    for (int i : todo) {
      if (stop->load() != 0) break;
      running = 1;
      const auto [status, message] = train_run(out, plan.runs[i]);
      running = 0;
      result(i, status, message);
      line();
      if (status == kStopped) break;
    }
  } else if (cluster::rank() == 0) {
    // the queue: every rank asks when free (first with no result), and gets the next run or,
    // once they are out or a signal came, the end. Waiting polls every 20 ms: no core spins
    line();
    size_t next = 0;
    int serving = ranks - 1;
    while (serving > 0) {
      int from = 0;
      if (!cluster::waiting(kTagAsk, &from)) {
        const timespec pause{0, 20 * 1000 * 1000};
        nanosleep(&pause, nullptr);
        continue;
      }
      const std::string ask = cluster::receive(kTagAsk, &from);
      Reader r(ask, "sweep message from rank " + std::to_string(from));
      const int index = r.i32("run");
      if (index >= 0) {
        const auto status = static_cast<RunStatus>(r.i32("status"));
        const std::string message = r.str("message", size_t(1) << 16);
        if (index >= n) r.fail("a run outside the plan");
        --running;
        result(index, status, message);
        line();
      }
      Writer w;
      if (next < todo.size() && stop->load() == 0 && stopped == 0) {
        w.i32(todo[next++]);
        ++running;
      } else {
        w.i32(-1);
        --serving;
      }
      cluster::send(from, kTagGive, w.data());
    }
  } else {
    int index = -1;
    RunStatus status = kFinished;
    std::string message;
    for (;;) {
      Writer w;
      w.i32(index);
      if (index >= 0) {
        w.i32(status);
        w.str(message.substr(0, 60000));
      }
      cluster::send(0, kTagAsk, w.data());
      int from = 0;
      const std::string give = cluster::receive(kTagGive, &from);
      Reader r(give, "sweep message from rank 0");
      index = r.i32("run");
      if (index < 0) break;
      if (index >= n) r.fail("a run outside the plan");
      std::tie(status, message) = train_run(out, plan.runs[index]);
    }
    return 0;
  }
  if (stopped > 0 || stop->load() != 0) {
    std::fprintf(stderr, "sweep: stopped; run it again to go on where it stopped\n");
    return 130;
  }
  if (failures > 0)
    throw Error("sweep " + plan_path + ": " + std::to_string(failures) + " of " +
                std::to_string(n) + " runs failed (each named above); the others are done");
  return 0;
}

}  // namespace superl
