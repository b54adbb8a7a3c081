// checkpoints and resume: a run stopped at episode K (cleanly, by a signal, or killed at any
// moment) and resumed gives the same final checkpoint, byte for byte, and the same CSV rows as
// one uninterrupted run; periodic checkpoints are pruned; every kind of bad input is refused
// with a message naming the file or flag and the reason, before the run folder is touched.
#include <signal.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "core/serial.h"
#include "run/csv_sink.h"
#include "run/checkpoint.h"
#include "run/run_state.h"
#include "cli/policy.h"
#include "cli/train.h"
#include "run_helpers.h"

using namespace superl;
using namespace superl::test;
namespace fs = std::filesystem;

namespace {

std::string error_of_train(const TrainOptions& opt) {
  return test::error_message([&] { train(opt); });
}

// replace the first `from` in a run's config.toml by `to`
void edit_config(const std::string& folder, const std::string& from, const std::string& to) {
  std::string cfg = read_file(folder + "/config.toml");
  const size_t at = cfg.find(from);
  REQUIRE(at != std::string::npos);
  cfg.replace(at, from.size(), to);
  write_file_atomic(folder + "/config.toml", cfg);
}

TrainOptions resume_of(const std::string& folder, int episodes, int threads = 1) {
  TrainOptions opt;
  opt.resume = folder;
  opt.episodes = episodes;
  opt.threads = threads;
  opt.quiet = true;
  return opt;
}

// the first episode in [lo, hi] whose row says `reason`, or -1
int first_episode_with(const std::string& csv, const std::string& reason, int lo, int hi) {
  const auto rows = lines_of(csv);
  for (int e = lo; e <= hi && e < static_cast<int>(rows.size()); ++e)
    if (rows[e].find("," + reason + ",") != std::string::npos) return e;
  return -1;
}

void require_same_run(const std::string& a, const std::string& b) {
  CHECK(read_file(a + "/checkpoints/final.ckpt") == read_file(b + "/checkpoints/final.ckpt"));
  // the policy it hands over: the same candidates, scored the same
  REQUIRE(path_exists(b + "/checkpoints/best.ckpt"));
  CHECK(read_file(a + "/checkpoints/best.ckpt") == read_file(b + "/checkpoints/best.ckpt"));
  CHECK(csv_rows(a + "/episodes.csv") == csv_rows(b + "/episodes.csv"));
  if (path_exists(b + "/genetic.csv"))
    CHECK(csv_rows(a + "/genetic.csv") == csv_rows(b + "/genetic.csv"));
  CHECK(read_file(a + "/config.toml") == read_file(b + "/config.toml"));
}

// a metrics sink that asks the run to stop at one episode, as SIGINT does
class StopAt : public MetricsSink {
 public:
  StopAt(int episode, std::atomic<int>& flag) : episode_(episode), flag_(flag) {}
  void episode(const EpisodeRecord& e) override {
    if (e.episode == episode_) flag_.store(SIGINT);
  }

 private:
  int episode_;
  std::atomic<int>& flag_;
};

// RLIMIT_FSIZE for a scope: writes that would grow a file beyond `bytes` fail with EFBIG
// (SIGXFSZ ignored meanwhile); both restored on exit
struct FileSizeLimit {
  rlimit saved{};
  struct sigaction saved_action {};
  explicit FileSizeLimit(rlim_t bytes) {
    REQUIRE(getrlimit(RLIMIT_FSIZE, &saved) == 0);
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    sigaction(SIGXFSZ, &ignore, &saved_action);
    rlimit small = saved;
    small.rlim_cur = bytes;
    REQUIRE(setrlimit(RLIMIT_FSIZE, &small) == 0);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved);
    sigaction(SIGXFSZ, &saved_action, nullptr);
  }
};

// uniform random actions for a task, from one seeded stream whose state a test can rewind
struct RandomActions {
  const TaskInfo& info;
  Rng rng{3, Stream::kTest};
  std::vector<float> values;
  explicit RandomActions(const TaskInfo& i) : info(i), values(std::max(1, i.nact)) {}
  Action next() {
    if (info.discrete) return Action::discrete(static_cast<int>(rng.below(info.nact)));
    for (float& v : values) v = static_cast<float>(rng.uniform(-1.0, 1.0));
    return Action::continuous(values.data());
  }
};

// the state of `from` written and read back into `to` (restarted first), as a checkpoint does
void copy_task_state(const Task& from, Task& to) {
  Writer w;
  from.save_state(w);
  to.restart();
  Reader r(w.data(), "task state");
  to.load_state(r);
  r.finish();
}

}  // namespace

TEST_CASE("resume is exact: K episodes, stop, resume to 2K equals 2K straight", "[resume]") {
  struct Case {
    const char* task;
    const char* algo;
    bool easy;           // a scene with frequent successes: the checkpoint falls after one
    const char* extra;   // one more --set
  };
  const Case cases[] = {
      {"aquatic", "ppo", true, nullptr},
      {"aquatic", "gppo", true, nullptr},
      {"indoor", "rainbow", true, nullptr},
      {"indoor", "sgrainbow", false, nullptr},
      {"indoor", "grainbow", true, nullptr},
      {"indoor", "rainbow", false, "rainbow.noisy=true,rainbow.c51=true,rainbow.n_step=3"},
      // locomotion: the normalisers' running state carries over. The presets' annealed rate
      // spreads over the run's total, which this test changes on resume (6, then 12
      // episodes): off here; the stop-request test resumes an annealed run to its own total
      {"hopper", "ppo", false, "ppo.anneal_lr=false"},
      {"hopper", "gppo", false, "ppo.anneal_lr=false"},
      // several environments in lockstep: the checkpoint falls in the others' episodes, so
      // their tasks, observations and episode sums carry over, and the learner's rows of each
      {"hopper", "ppo", false, "ppo.anneal_lr=false,ppo.envs=2"},
      {"hopper", "gppo", false, "ppo.anneal_lr=false,ppo.envs=3"},
      {"aquatic", "ppo", true, "ppo.envs=2"},
      {"indoor", "ppo", true, "ppo.envs=2"},
      // what these tasks read of the physics before a step (the bodies' positions one substep
      // behind, the contact forces) carries over too
      {"ant", "ppo", false, "ppo.anneal_lr=false,ppo.envs=2"},
      // the off-policy learners: the replay buffer, the streams and every network's optimizer
      {"hopper", "td3", false, nullptr},
      {"hopper", "ddpg", false, nullptr},
      {"hopper", "sac", false, nullptr},
      {"aquatic", "gtd3", true, nullptr},
      {"hopper", "gddpg", false, nullptr},
      {"aquatic", "gsac", true, nullptr},
      // ERL: the population's genomes carry over, the learner's replay holds their steps
      {"hopper", "erl", false, nullptr},
      {"indoor", "erl-rainbow", true, nullptr},
      // PDERL: the members' genetic memories carry over too (over ERL's networks, their layer
      // norms' gains and offsets in every genome and Adam)
      {"hopper", "pderl", false, nullptr},
      {"indoor", "pderl-rainbow", true, nullptr},
      {"aquatic", "pderl-ppo", true, nullptr},
  };
  const int total = 12;
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.task << " " << c.algo << (c.extra ? " " : "") << (c.extra ? c.extra : "")) {
      TempRoot tmp;
      const std::string scene =
          !c.easy ? "" : std::string(c.task) == "aquatic" ? easy_aquatic_scene(tmp.path)
                                                          : easy_indoor_scene(tmp.path);
      auto options = [&](int episodes, const std::string& out, int threads) {
        TrainOptions o = tiny_run(c.task, c.algo, episodes, tmp.path + out, 7, threads, scene);
        if (c.extra) set_keys(o, c.extra);
        o.checkpoint_every = 4;
        return o;
      };
      const TrainResult straight = train(options(total, "/straight", 1));
      // stop right after a success when the scene makes them likely, so that the resumed
      // episode continues from the robot's pose
      int stop = total / 2;
      if (c.easy) {
        stop = first_episode_with(straight.folder + "/episodes.csv", "success", 3, total - 2);
        REQUIRE(stop > 0);
      }
      const TrainResult first = train(options(stop, "/stopped", 2));
      CHECK(path_exists(first.folder + "/checkpoints/final.ckpt"));
      TrainOptions more = resume_of(first.folder, total, 2);
      more.checkpoint_every = 4;
      const TrainResult resumed = train(more);
      CHECK(resumed.start_episode == stop);
      CHECK(resumed.episodes == total);
      CHECK(resumed.env_steps == straight.env_steps);
      CHECK(resumed.evaluations == straight.evaluations);
      CHECK(resumed.genetic_updates == straight.genetic_updates);
      CHECK(resumed.best_success_rate == straight.best_success_rate);
      CHECK(resumed.champion == straight.champion);
      CHECK(resumed.champion_episodes == straight.champion_episodes);
      CHECK(resumed.champion_steps == straight.champion_steps);
      CHECK(resumed.champion_success_rate == straight.champion_success_rate);
      CHECK(resumed.champion_return == straight.champion_return);
      require_same_run(resumed.folder, straight.folder);
    }
  }
}

TEST_CASE("resume after a kill: CSV rows beyond the last checkpoint are cut, then identical",
          "[resume]") {
  TempRoot tmp;
  const std::string scene = easy_aquatic_scene(tmp.path);
  TrainOptions opt = tiny_run("aquatic", "gppo", 10, tmp.path + "/straight", 7, 2, scene);
  opt.checkpoint_every = 4;
  opt.keep_checkpoints = 0;
  const TrainResult straight = train(opt);
  // the state a kill -9 after episode 7 leaves: checkpoint 4 is the newest whole one, a later
  // one was being written (its temporary), the CSVs ran on and their last line is cut short
  const std::string killed = tmp.path + "/killed";
  fs::create_directories(killed + "/checkpoints");
  fs::copy_file(straight.folder + "/config.toml", killed + "/config.toml");
  fs::copy_file(straight.folder + "/checkpoints/ep000004.ckpt",
                killed + "/checkpoints/ep000004.ckpt");
  const std::string partial = read_file(straight.folder + "/checkpoints/ep000008.ckpt");
  write_file_atomic(killed + "/checkpoints/ep000008.ckpt.tmp.4242", partial.substr(0, 1000));
  auto cut = [&](const std::string& name, int rows, const std::string& tail) {
    const auto lines = lines_of(straight.folder + "/" + name);
    std::string text;
    for (int i = 0; i <= rows; ++i) text += lines[i] + "\n";
    write_file_atomic(killed + "/" + name, text + tail);
  };
  cut("episodes.csv", 7, "8,1000,12");
  cut("genetic.csv", 3, "");
  // the config says 10 episodes: resume finishes the run
  const TrainResult resumed = train(resume_of(killed, 0));
  CHECK(resumed.start_episode == 4);
  require_same_run(killed, straight.folder);
  CHECK_FALSE(path_exists(killed + "/checkpoints/ep000008.ckpt.tmp.4242"));
}

TEST_CASE("a stop request finishes the episode, writes a checkpoint and resumes exactly",
          "[resume]") {
  // hopper's ppo anneals its rate over the run's total: a stopped run resumed to the same total
  // is the same run
  for (const auto& [task, algo] : {std::pair<const char*, const char*>{"indoor", "sgrainbow"},
                                   {"hopper", "ppo"}}) {
    DYNAMIC_SECTION(task << " " << algo) {
      TempRoot tmp;
      std::atomic<int> flag{0};
      StopAt stop_at(5, flag);
      TrainOptions opt = tiny_run(task, algo, 10, tmp.path + "/a");
      opt.checkpoint_every = 0;
      opt.stop = &flag;
      opt.sinks.push_back(&stop_at);
      const TrainResult stopped = train(opt);
      CHECK(stopped.interrupted == SIGINT);
      CHECK(stopped.episodes == 5);
      CHECK(stopped.checkpoint == "checkpoints/ep000005.ckpt");
      CHECK(path_exists(stopped.folder + "/checkpoints/ep000005.ckpt"));
      // an interrupted run does not look finished
      CHECK_FALSE(path_exists(stopped.folder + "/checkpoints/final.ckpt"));
      CHECK_FALSE(path_exists(stopped.folder + "/summary.json"));
      CHECK(lines_of(stopped.folder + "/episodes.csv").size() == 6);
      // the checkpoint is a policy for eval/verify too
      CHECK(load_checkpoint(stopped.folder + "/checkpoints/ep000005.ckpt").task == task);

      const TrainResult resumed = train(resume_of(stopped.folder, 0));
      CHECK(resumed.interrupted == 0);
      CHECK(path_exists(stopped.folder + "/summary.json"));
      const TrainResult straight = train(tiny_run(task, algo, 10, tmp.path + "/b"));
      require_same_run(stopped.folder, straight.folder);
    }
  }
}

TEST_CASE("a standalone strategy's run resumes exactly: stopped inside a generation, periodic "
          "checkpoints between generations", "[resume][ga]") {
  // tiny_run's GA and CEM-TD3 play 8 episodes a generation: a stop asked at episode 11 finishes
  // the generation (16), a checkpoint every 12 episodes falls after the generation that
  // crosses 12. CEM-TD3's state holds its TD3 critic and replay, trained from generation 1 on
  for (const char* algo : {"ga", "cem-td3"}) {
    DYNAMIC_SECTION(algo) {
      TempRoot tmp;
      std::atomic<int> flag{0};
      StopAt stop_at(11, flag);
      TrainOptions opt = tiny_run("aquatic", algo, 40, tmp.path + "/a");
      opt.checkpoint_every = 12;
      opt.stop = &flag;
      opt.sinks.push_back(&stop_at);
      const TrainResult stopped = train(opt);
      CHECK(stopped.interrupted == SIGINT);
      CHECK(stopped.episodes == 16);
      CHECK(stopped.evaluations == 2);
      CHECK(stopped.checkpoint == "checkpoints/ep000016.ckpt");
      CHECK(lines_of(stopped.folder + "/episodes.csv").size() == 17);
      CHECK(lines_of(stopped.folder + "/genetic.csv").size() == 3);

      TrainOptions more = resume_of(stopped.folder, 0, 2);
      more.checkpoint_every = 12;
      const TrainResult resumed = train(more);
      CHECK(resumed.interrupted == 0);
      CHECK(resumed.episodes == 40);
      TrainOptions straight_opt = tiny_run("aquatic", algo, 40, tmp.path + "/b");
      straight_opt.checkpoint_every = 12;
      straight_opt.keep_checkpoints = 0;  // all (CEM-TD3 keeps one by default)
      const TrainResult straight = train(straight_opt);
      CHECK(straight.episodes == 40);
      CHECK(straight.evaluations == 5);
      require_same_run(stopped.folder, straight.folder);
      // generations end at 8, 16, 24, 32, 40: periodic checkpoints after those that crossed 12
      // and 24; the one that crossed 36 is the last, which writes final.ckpt instead
      const std::string ck = straight.folder + "/checkpoints/";
      CHECK(path_exists(ck + "ep000016.ckpt"));
      CHECK(path_exists(ck + "ep000024.ckpt"));
      CHECK_FALSE(path_exists(ck + "ep000032.ckpt"));
      CHECK_FALSE(path_exists(ck + "ep000040.ckpt"));
      CHECK(path_exists(ck + "final.ckpt"));
    }
  }
}

TEST_CASE("periodic checkpoints keep the newest M; final.ckpt and best.ckpt always stay",
          "[resume]") {
  TempRoot tmp;
  auto names = [](const std::string& folder) { return list_folder(folder + "/checkpoints"); };
  TrainOptions opt = tiny_run("aquatic", "ppo", 10, tmp.path);
  opt.checkpoint_every = 2;
  opt.keep_checkpoints = 2;
  const TrainResult two = train(opt);
  CHECK(names(two.folder) == std::vector<std::string>(
                                 {"best.ckpt", "ep000006.ckpt", "ep000008.ckpt", "final.ckpt"}));
  // unless told, the learner's number: 3, and 1 for those whose checkpoints hold a replay
  // buffer (td3, ddpg, sac)
  opt.keep_checkpoints = -1;
  CHECK(names(train(opt).folder) ==
        std::vector<std::string>(
            {"best.ckpt", "ep000004.ckpt", "ep000006.ckpt", "ep000008.ckpt", "final.ckpt"}));
  TrainOptions td3 = tiny_run("aquatic", "td3", 10, tmp.path);
  td3.checkpoint_every = 2;
  CHECK(names(train(td3).folder) ==
        std::vector<std::string>({"best.ckpt", "ep000008.ckpt", "final.ckpt"}));
  opt.keep_checkpoints = 0;  // all
  const TrainResult all = train(opt);
  CHECK(names(all.folder) ==
        std::vector<std::string>({"best.ckpt", "ep000002.ckpt", "ep000004.ckpt", "ep000006.ckpt",
                                  "ep000008.ckpt", "final.ckpt"}));
  // the same training state, whatever the file: checkpoint 8 of both runs is one file
  CHECK(read_file(two.folder + "/checkpoints/ep000008.ckpt") ==
        read_file(all.folder + "/checkpoints/ep000008.ckpt"));
  const CheckpointHeader h = load_checkpoint_header(all.folder + "/checkpoints/ep000006.ckpt");
  CHECK(h.episode == 6);
  CHECK(h.version == kCheckpointVersion);  // the format this superl writes (run/checkpoint.h)
  opt.checkpoint_every = 0;
  const TrainResult none = train(opt);
  CHECK(names(none.folder) == std::vector<std::string>({"best.ckpt", "final.ckpt"}));
}

TEST_CASE("full-state checkpoints re-encode byte for byte", "[resume][checkpoint]") {
  // the training state of a real run read into a fresh task and learner and written again
  TempRoot tmp;
  for (const char* algo : {"gppo", "sgrainbow", "grainbow", "gtd3", "gsac"}) {
    DYNAMIC_SECTION(algo) {
      const std::string a = algo;
      const std::string task = a == "sgrainbow" || a == "grainbow" ? "indoor" : "aquatic";
      const TrainResult r = train(tiny_run(task, algo, 5, tmp.path));
      const std::string path = r.folder + "/checkpoints/final.ckpt";
      const std::string bytes = read_file(path);
      const TrainingCheckpoint ck = decode_training_checkpoint(bytes, path);
      CHECK(encode_checkpoint(ck) == bytes);
      CHECK(ck.episode == 5);

      const RunConfig cfg = read_run_config(r.folder);
      LoadedTask lt = load_task(cfg.run.task, cfg.run.scene);
      auto learner = make_learner(algo_spec(cfg.run.algo), lt.task->info(), cfg);
      lt.task->restart();
      Reader all(ck.state, "state");
      all.section("TRNR", "trainer");
      all.section("GENE", "genetic");
      Reader task_state = all.section("TASK", "task");
      Reader learner_state = all.section("LRNR", "learner");
      const std::string task_bytes(task_state.cursor(), task_state.left());
      const std::string learner_bytes(learner_state.cursor(), learner_state.left());
      lt.task->load_state(task_state);
      task_state.finish();
      learner->load_state(learner_state);
      learner_state.finish();
      Writer tw, lw;
      lt.task->save_state(tw);
      learner->save_state(lw);
      CHECK(tw.data() == task_bytes);
      CHECK(lw.data() == learner_bytes);
      CHECK(std::equal(ck.policy.genome.begin(), ck.policy.genome.end(), learner->genome()));
    }
  }
}

TEST_CASE("a task restored between episodes continues bit for bit, also after a success",
          "[resume]") {
  TempRoot tmp;
  for (const char* name : {"aquatic", "indoor"}) {
    DYNAMIC_SECTION(name) {
      const bool aquatic = std::string(name) == "aquatic";
      const std::string scene = aquatic ? easy_aquatic_scene(tmp.path) : easy_indoor_scene(tmp.path);
      LoadedTask a = load_task(name, scene), b = load_task(name, scene);
      const TaskInfo& info = a.task->info();
      RandomActions actions(info);
      std::vector<float> obs_a(info.nobs);
      // episodes until one ends in a success: the next one keeps the pose
      a.task->restart();
      Terminal last = Terminal::kNone;
      int episode = 0;
      while (last != Terminal::kSuccess && episode < 200) {
        Rng rng(5, Stream::kEpisode, ++episode);
        a.task->reset(rng);
        last = Terminal::kNone;
        while (last == Terminal::kNone) last = a.task->step(actions.next()).terminal;
      }
      REQUIRE(last == Terminal::kSuccess);
      copy_task_state(*a.task, *b.task);
      // the next two episodes on both, the same actions: identical observations and rewards
      const Rng::State action_state = actions.rng.state();
      std::vector<float> trace_a, trace_b;
      for (LoadedTask* t : {&a, &b}) {
        actions.rng.set_state(action_state);
        std::vector<float>& trace = t == &a ? trace_a : trace_b;
        for (int e = 1; e <= 2; ++e) {
          Rng rng(5, Stream::kEpisode, episode + e);
          t->task->reset(rng);
          StepResult s;
          while (s.terminal == Terminal::kNone) {
            s = t->task->step(actions.next());
            t->task->observe(obs_a.data());
            trace.insert(trace.end(), obs_a.begin(), obs_a.end());
            trace.push_back(static_cast<float>(s.reward));
          }
        }
      }
      REQUIRE(trace_a.size() == trace_b.size());
      CHECK(std::memcmp(trace_a.data(), trace_b.data(), sizeof(float) * trace_a.size()) == 0);
    }
  }
}

TEST_CASE("a task restored in the middle of an episode continues bit for bit", "[resume]") {
  // what a run with several environments checkpoints: the others stand inside their episodes.
  // The saved state is the observation's and the next step's whole input, including what a
  // task reads of the physics' derived quantities (Ant's torso position one substep behind,
  // Reacher-v4's distance before the step, the contact forces in Ant's observation)
  TempRoot tmp;
  struct Case {
    std::string task, scene;
  };
  std::vector<Case> cases;
  for (const TaskSpec& t : task_specs()) cases.push_back({t.name, ""});
  cases.push_back(
      {"ant", edited_scene("ant", {{"locomotion_version", "4"}}, tmp.path + "/a4.xml")});
  cases.push_back(
      {"reacher", edited_scene("reacher", {{"locomotion_version", "4"}}, tmp.path + "/r4.xml")});
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.task << (c.scene.empty() ? "" : " v4")) {
      LoadedTask a = load_task(c.task, c.scene), b = load_task(c.task, c.scene);
      const TaskInfo& info = a.task->info();
      RandomActions actions(info);
      std::vector<float> obs(info.nobs);
      // into an episode that lasts: a few steps past its start (an episode that ends first
      // is followed by another)
      a.task->restart();
      int episode = 0, steps = 0;
      while (steps < 7) {
        Rng rng(5, Stream::kEpisode, ++episode);
        a.task->reset(rng);
        steps = 0;
        StepResult s;
        while (steps < 7 && s.terminal == Terminal::kNone) {
          s = a.task->step(actions.next());
          ++steps;
        }
        if (s.terminal != Terminal::kNone) steps = 0;
      }
      copy_task_state(*a.task, *b.task);
      CHECK(b.task->steps() == a.task->steps());
      // the rest of the episode on both, the same actions: identical observations and rewards
      const Rng::State action_state = actions.rng.state();
      std::vector<float> trace_a, trace_b;
      for (LoadedTask* t : {&a, &b}) {
        actions.rng.set_state(action_state);
        std::vector<float>& trace = t == &a ? trace_a : trace_b;
        StepResult s;
        for (int k = 0; k < 40 && s.terminal == Terminal::kNone; ++k) {
          s = t->task->step(actions.next());
          t->task->observe(obs.data());
          trace.insert(trace.end(), obs.begin(), obs.end());
          trace.push_back(static_cast<float>(s.reward));
          trace.push_back(static_cast<float>(s.terminal));
        }
      }
      REQUIRE(trace_a.size() == trace_b.size());
      CHECK(std::memcmp(trace_a.data(), trace_b.data(), sizeof(float) * trace_a.size()) == 0);
    }
  }
}

TEST_CASE("resume refuses what it cannot continue exactly, naming the reason", "[resume]") {
  TempRoot tmp;
  const TrainResult run = train(tiny_run("aquatic", "ppo", 4, tmp.path + "/runs"));
  const std::string folder = run.folder, final_ckpt = folder + "/checkpoints/final.ckpt";
  const std::string good = read_file(final_ckpt);
  const std::string episodes_csv = read_file(folder + "/episodes.csv");
  auto copy_run = [&](const std::string& name) {
    const std::string to = tmp.path + "/" + name;
    fs::copy(folder, to, fs::copy_options::recursive);
    return to;
  };
  auto usage_error = [](const TrainOptions& opt) {
    try {
      train(opt);
    } catch (const UsageError& e) {
      CHECK(e.exit_code() == kExitUsage);
      return std::string(e.what());
    } catch (const Error& e) {
      return std::string("not a usage error: ") + e.what();
    }
    return std::string("<accepted>");
  };

  SECTION("not a run folder, no checkpoint yet, nothing left to train") {
    CHECK_THAT(usage_error(resume_of(tmp.path, 8)), Catch::Contains("not a superl run folder"));
    CHECK_THAT(usage_error(resume_of(tmp.path + "/nowhere", 8)), Catch::Contains("not a folder"));
    const std::string empty = copy_run("empty");
    fs::remove(empty + "/checkpoints/final.ckpt");
    CHECK_THAT(usage_error(resume_of(empty, 8)), Catch::Contains("no checkpoint"));
    CHECK_THAT(usage_error(resume_of(folder, 0)), Catch::Contains("has finished its 4 episodes"));
    CHECK_THAT(usage_error(resume_of(folder, 3)), Catch::Contains("fewer than the 4 episodes"));
  }
  SECTION("damaged checkpoints: truncated, flipped byte, wrong magic, newer version") {
    auto error_with = [&](const std::string& bytes) {
      write_file_atomic(final_ckpt, bytes);
      std::string e = error_of_train(resume_of(folder, 8));
      write_file_atomic(final_ckpt, good);
      CHECK_THAT(e, Catch::Contains(final_ckpt));
      return e;
    };
    CHECK_THAT(error_with(good.substr(0, good.size() / 2)), Catch::Contains("truncated"));
    CHECK_THAT(error_with(good.substr(0, 20)), Catch::Contains("truncated"));
    CHECK_THAT(error_with(good + "junk"), Catch::Contains("unexpected bytes"));
    // the last payload byte, one in the middle, the header's episode field
    const size_t episode_at = decode_checkpoint_header(good, "final").header_bytes - 24;
    for (size_t at : {good.size() - 1, good.size() / 2, episode_at}) {
      std::string flipped = good;
      flipped[at] ^= 0x01;
      CHECK_THAT(error_with(flipped), Catch::Contains("checksum"));
    }
    std::string magic = good;
    magic[1] = 'x';
    CHECK_THAT(error_with(magic), Catch::Contains("wrong magic"));
    std::string newer = good;
    const uint32_t v = kCheckpointVersion + 1;
    std::memcpy(&newer[8], &v, 4);
    CHECK_THAT(error_with(newer), Catch::Contains("newer than this superl reads"));
    CHECK_THAT(error_with(encode_checkpoint(load_checkpoint(final_ckpt))),
               Catch::Contains("holds a policy only"));
    // nothing was touched by the refusals
    CHECK(read_file(folder + "/episodes.csv") == episodes_csv);
  }
  SECTION("a checkpoint of another task and algo, or of another network size") {
    const TrainResult indoor = train(tiny_run("indoor", "rainbow", 2, tmp.path + "/indoor"));
    const std::string other = copy_run("other");
    fs::copy_file(indoor.folder + "/checkpoints/final.ckpt", other + "/checkpoints/final.ckpt",
                  fs::copy_options::overwrite_existing);
    CHECK_THAT(error_of_train(resume_of(other, 8)),
               Catch::Contains("is indoor/rainbow but the run's config.toml says aquatic/ppo"));
    const std::string resized = copy_run("resized");
    edit_config(resized, "actor_hidden = 32", "actor_hidden = 16");
    CHECK_THAT(error_of_train(resume_of(resized, 8)),
               Catch::Contains("3-32-32-2") && Catch::Contains("does not match task aquatic"));
  }
  SECTION("an edited config.toml, missing CSV rows") {
    const std::string edited = copy_run("edited");
    edit_config(edited, "clip = 0.2", "clip = 0.1");
    CHECK_THAT(error_of_train(resume_of(edited, 8)),
               Catch::Contains("the run's config differs from the one this checkpoint was "
                               "written with (ppo.clip was 0.2, now 0.1)"));
    // comments, key order and the number's spelling are not the config: the run goes on
    const std::string reworded = copy_run("reworded");
    edit_config(reworded, "clip = 0.2", "clip = 2e-1");
    edit_config(reworded, "# surrogate clip", "# edited by hand: surrogate clip");
    CHECK(error_of_train(resume_of(reworded, 8)) == "<accepted>");
    const std::string lost = copy_run("lost");
    const auto rows = lines_of(lost + "/episodes.csv");
    write_file_atomic(lost + "/episodes.csv", rows[0] + "\n" + rows[1] + "\n");
    CHECK_THAT(error_of_train(resume_of(lost, 8)),
               Catch::Contains("episodes.csv has 1 complete rows") &&
                   Catch::Contains("rows are missing"));
  }
  SECTION("flags that would change the run are refused (exit 2)") {
    auto cli_error = [](std::vector<std::string> args) {
      CLI::App app;
      TrainFlags flags;
      add_train_flags(&app, flags);
      std::reverse(args.begin(), args.end());
      app.parse(args);
      try {
        train_options(flags);
      } catch (const UsageError& e) {
        return std::string(e.what());
      }
      return std::string("<accepted>");
    };
    CHECK_THAT(cli_error({"--resume", folder, "--task", "indoor"}),
               Catch::Contains("--task indoor") && Catch::Contains("has task aquatic"));
    CHECK_THAT(cli_error({"--resume", folder, "--algo", "gppo"}), Catch::Contains("has algo ppo"));
    CHECK_THAT(cli_error({"--resume", folder, "--seed", "8"}), Catch::Contains("has seed 7"));
    CHECK_THAT(cli_error({"--resume", folder, "--set", "ppo.clip=0.1"}),
               Catch::Contains("--set cannot be combined with --resume"));
    CHECK_THAT(cli_error({"--resume", folder, "--out", "elsewhere"}),
               Catch::Contains("--out cannot be combined"));
    CHECK_THAT(cli_error({"--resume", tmp.path}), Catch::Contains("not a superl run folder"));
    // the run's own values are fine
    CHECK(cli_error({"--resume", folder, "--task", "aquatic", "--seed", "7", "--episodes", "9"}) ==
          "<accepted>");
  }
}

TEST_CASE("a checkpoint that cannot be written is a clear error; the previous one stays",
          "[resume]") {
  TempRoot tmp;
  SECTION("a folder that is a file") {
    write_file_atomic(tmp.path + "/file", "x");
    try {
      write_file_atomic(tmp.path + "/file/final.ckpt", "data");
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK_THAT(e.what(), Catch::Contains("cannot write " + tmp.path + "/file/final.ckpt") &&
                               Catch::Contains("Not a directory"));
    }
  }
  SECTION("the file system refuses the bytes (file size limit): old file intact, no temporary") {
    const std::string path = tmp.path + "/old.ckpt";
    write_file_atomic(path, "previous");
    {
      FileSizeLimit limit(4096);
      try {
        write_file_atomic(path, std::string(10000, 'n'));
        FAIL("accepted");
      } catch (const Error& e) {
        CHECK_THAT(e.what(), Catch::Contains("cannot write " + path) &&
                                 Catch::Contains("File too large"));
      }
    }
    CHECK(read_file(path) == "previous");
    CHECK(list_folder(tmp.path) == std::vector<std::string>({"old.ckpt"}));
  }
  SECTION("a training run: the error names both checkpoints, resume then continues exactly") {
    TrainOptions opt = tiny_run("aquatic", "ppo", 4, tmp.path + "/a");
    opt.checkpoint_every = 2;
    const TrainResult first = train(opt);
    const std::string previous = read_file(first.folder + "/checkpoints/final.ckpt");
    REQUIRE(previous.size() > 40000);  // the limit below stops checkpoints, not CSV rows
    TrainOptions more = resume_of(first.folder, 8);
    more.checkpoint_every = 2;
    std::string error;
    {
      FileSizeLimit limit(32768);
      error = error_of_train(more);
    }
    CHECK_THAT(error, Catch::Contains("cannot write " + first.folder + "/checkpoints/ep000006.ckpt") &&
                          Catch::Contains("the previous checkpoint checkpoints/final.ckpt is intact"));
    CHECK(read_file(first.folder + "/checkpoints/final.ckpt") == previous);
    CHECK_FALSE(path_exists(first.folder + "/checkpoints/ep000006.ckpt"));
    // rows 5 and 6 were written before the failure; resume cuts them and runs them again
    CHECK(lines_of(first.folder + "/episodes.csv").size() == 7);
    const TrainResult resumed = train(more);
    CHECK(resumed.start_episode == 4);
    TrainOptions straight_opt = tiny_run("aquatic", "ppo", 8, tmp.path + "/b");
    straight_opt.checkpoint_every = 2;
    const TrainResult straight = train(straight_opt);
    require_same_run(first.folder, straight.folder);
  }
}

TEST_CASE("run folders of checkpoint format 2 hold numbers of version 1: refused by name and "
          "left as they were, their policies still load",
          "[resume]") {
  // tests/fixtures/v2/<task>_<algo>: 6-episode runs made by superl before the architecture
  // refactor (checkpoint format 2, config.toml with every algorithm's section and 17-digit
  // floats). Their numbers are version 1: this superl computes version kNumericsVersion, so
  // --resume refuses them (a run cannot go on exactly), and touches none of their files
  static_assert(kNumericsVersion > 1, "a version-1 superl resumes these folders: test that");
  TempRoot tmp;
  for (const char* name : {"indoor_sgrainbow", "aquatic_gppo"}) {
    DYNAMIC_SECTION(name) {
      const std::string fixture = fixtures_dir() + "/v2/" + name;
      REQUIRE(is_directory(fixture));
      REQUIRE(load_checkpoint_header(fixture + "/checkpoints/final.ckpt").version == 2);
      const std::string folder = tmp.path + "/" + name;
      fs::copy(fixture, folder, fs::copy_options::recursive);
      std::vector<std::pair<std::string, std::string>> before;
      for (const auto& e : fs::recursive_directory_iterator(folder))
        if (e.is_regular_file()) before.push_back({e.path().string(), read_file(e.path().string())});
      CHECK_THAT(error_of_train(resume_of(folder, 9)),
                 Catch::Contains("checkpoints/final.ckpt") &&
                     Catch::Contains("written by a superl whose numbers are version 1; this "
                                     "superl computes version " +
                                     std::to_string(kNumericsVersion)) &&
                     Catch::Contains("start a new run"));
      std::vector<std::pair<std::string, std::string>> after;
      for (const auto& e : fs::recursive_directory_iterator(folder))
        if (e.is_regular_file()) after.push_back({e.path().string(), read_file(e.path().string())});
      std::sort(before.begin(), before.end());
      std::sort(after.begin(), after.end());
      CHECK(after == before);
      // the policy in the file is still the one it was: eval, render and verify read it
      const LoadedPolicy p = load_policy("eval", folder, "", "");
      REQUIRE(p.policy != nullptr);
      CHECK(p.algo->name == std::string(std::string(name) == "aquatic_gppo" ? "gppo" : "sgrainbow"));
    }
  }
}
