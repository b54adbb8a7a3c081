// io/video: off-screen frames of both scenes are not blank and change over time (indoor: the
// robot drives; aquatic: the waves move with zero thrust); the drawn laser is the task's scan;
// ffmpeg makes an H.264 MP4 of the right size and frame count, the right way up; a missing or
// failing ffmpeg is a clear error that leaves no file under the final name; render_episodes shows
// exactly the episodes its seed defines, one frame per speed/fps simulated seconds; bad options
// are usage errors.
#include <sys/stat.h>
#include <unistd.h>
#include <xmmintrin.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/fs.h"
#include "io/video.h"
#include "run_helpers.h"
#include "sim/registry.h"

using namespace superl;

namespace {

// small frames keep the suite fast: llvmpipe's cost is mostly per frame, not per pixel
constexpr int kWidth = 160, kHeight = 120;

// the same action every step: a discrete index or a continuous vector
class ConstantPolicy final : public Policy {
 public:
  ConstantPolicy(int index, std::vector<float> values) : index_(index), values_(std::move(values)) {}
  int genome_size() const override { return 0; }
  float* genome() override { return nullptr; }
  const float* genome() const override { return nullptr; }
  void act(const float* obs, int* index, float* values) override {
    *index = index_;
    for (size_t i = 0; i < values_.size(); ++i) values[i] = values_[i];
  }
  void scores(const float*, float* out) override {
    for (size_t i = 0; i < values_.size(); ++i) out[i] = values_[i];
  }
  std::unique_ptr<Policy> clone() const override {
    return std::make_unique<ConstantPolicy>(*this);
  }
  PolicyHead output_head() const override { return {}; }  // no network, never in a checkpoint

 private:
  int index_;
  std::vector<float> values_;
};

// indoor: straight ahead (turn rate 0, the middle action); aquatic: both thrusters off
ConstantPolicy idle_policy(const TaskInfo& info) {
  if (info.discrete) return ConstantPolicy(info.nact / 2, {});
  return ConstantPolicy(0, std::vector<float>(info.nact, 0.0f));
}

Action idle_action(const TaskInfo& info, const std::vector<float>& zeros) {
  return info.discrete ? Action::discrete(info.nact / 2) : Action::continuous(zeros.data());
}

VideoOptions small_options() {
  VideoOptions o;
  o.width = kWidth;
  o.height = kHeight;
  return o;
}

// standard deviation of the luminance, 0..255
double luminance_stddev(const std::vector<unsigned char>& rgb) {
  const size_t n = rgb.size() / 3;
  double sum = 0.0, sum2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double y = 0.299 * rgb[3 * i] + 0.587 * rgb[3 * i + 1] + 0.114 * rgb[3 * i + 2];
    sum += y;
    sum2 += y * y;
  }
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean));
}

// fraction of pixels where any channel differs by more than `tolerance`
double changed_fraction(const std::vector<unsigned char>& a, const std::vector<unsigned char>& b,
                        int tolerance) {
  size_t changed = 0;
  for (size_t i = 0; i + 2 < a.size(); i += 3) {
    bool differs = false;
    for (int c = 0; c < 3; ++c) differs |= std::abs(int(a[i + c]) - int(b[i + c])) > tolerance;
    changed += differs;
  }
  return static_cast<double>(changed) / (a.size() / 3);
}

bool file_exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

// output of a shell command (ffprobe), trailing newlines removed
std::string run(const std::string& command) {
  FILE* p = popen(command.c_str(), "r");
  REQUIRE(p != nullptr);
  std::string out;
  char buf[512];
  while (size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  pclose(p);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

std::string probe(const std::string& mp4) {
  return run("ffprobe -v error -select_streams v:0 -count_frames -show_entries "
             "stream=codec_name,width,height,nb_read_frames -of csv=p=0 '" + mp4 + "'");
}

// sets PATH for the scope of one test, restoring it after
class ScopedPath {
 public:
  explicit ScopedPath(const char* value) {
    const char* old = std::getenv("PATH");
    had_ = old != nullptr;
    if (had_) old_ = old;
    setenv("PATH", value, 1);
  }
  ~ScopedPath() {
    if (had_)
      setenv("PATH", old_.c_str(), 1);
    else
      unsetenv("PATH");
  }

 private:
  bool had_ = false;
  std::string old_;
};

}  // namespace

TEST_CASE("both scenes render non-blank frames that change over time", "[video]") {
  // the two tasks by name: what is expected (a laser, a moving sea, motion at rest) is theirs
  for (const char* name : {"indoor", "aquatic"}) {
    const TaskSpec& spec = task_spec(name);
    DYNAMIC_SECTION(spec.name) {
      LoadedTask lt = load_task(spec.name);
      Task& task = *lt.task;
      const TaskInfo& info = task.info();
      Rng rng(3, Stream::kTest);
      task.restart();
      task.reset(rng);
      // software GL must leave this thread's floating-point modes (rounding, flush-to-zero,
      // denormals-are-zero, exception masks) as they were: training in the same thread after a
      // video must compute the same numbers. The low 6 bits are sticky exception flags, which
      // change no result.
      constexpr unsigned int kModeBits = ~0x3fu;
      const unsigned int csr = _mm_getcsr() & kModeBits;
      SceneRenderer renderer(*lt.scene, task, small_options());
      const bool waves = spec.name == "aquatic";  // the task refreshes a height field
      std::vector<float> zeros(std::max(1, info.nact), 0.0f);
      // past the sea's build-up ramp, then two frames a second of simulated time apart
      const int steps_per_second = static_cast<int>(std::lround(1.0 / info.control_dt));
      for (int i = 0; i < 2 * steps_per_second; ++i)
        REQUIRE(task.step(idle_action(info, zeros)).terminal == Terminal::kNone);
      renderer.capture(task, true);
      std::vector<unsigned char> first(kWidth * kHeight * 3), second(first.size());
      renderer.render(1.0, 0.0, nullptr, first.data());
      // the task's decorations: indoor its laser (a line per ray), aquatic none
      int lines = 0;
      for (const Decoration& g : renderer.decorations()) lines += g.type == mjGEOM_LINE;
      CHECK(lines == (spec.name == "indoor" ? 19 : 0));
      std::vector<float> waves_first;
      if (waves) {
        const mjModel* m = renderer.model();
        const int h = m->geom_dataid[mj_name2id(m, mjOBJ_GEOM, "water")];
        const float* z = m->hfield_data + m->hfield_adr[h];
        waves_first.assign(z, z + m->hfield_nrow[h] * m->hfield_ncol[h]);
      }
      for (int i = 0; i < steps_per_second; ++i)
        REQUIRE(task.step(idle_action(info, zeros)).terminal == Terminal::kNone);
      renderer.capture(task, false);
      renderer.render(1.0, 0.0, nullptr, second.data());
      CHECK((_mm_getcsr() & kModeBits) == csr);

      // not blank: a uniform image has no luminance spread (indoor has ~70, sea and sky ~10)
      INFO("stddev " << luminance_stddev(first) << ", " << luminance_stddev(second));
      CHECK(luminance_stddev(first) > 4.0);
      CHECK(luminance_stddev(second) > 4.0);
      // moving: a second apart, a share of the pixels changed (rendering is deterministic, so
      // any change is motion; indoor ~65%, aquatic ~14% of pixels by more than 2 levels)
      const double changed = changed_fraction(first, second, 2);
      INFO("changed fraction " << changed);
      CHECK(changed > 0.03);
      if (waves) {
        // the height field itself was refreshed: the surface moved by centimetres
        const mjModel* m = renderer.model();
        const int h = m->geom_dataid[mj_name2id(m, mjOBJ_GEOM, "water")];
        const float* z = m->hfield_data + m->hfield_adr[h];
        double max_change = 0.0;
        for (size_t i = 0; i < waves_first.size(); ++i)
          max_change = std::max(max_change, std::fabs(double(z[i]) - waves_first[i]));
        const double metres = max_change * m->hfield_size[4 * h + 2];
        INFO("largest surface change " << metres << " m");
        CHECK(metres > 0.005);
      }
    }
  }
}

TEST_CASE("the drawn laser is the indoor task's own scan", "[video]") {
  LoadedTask lt = load_task("indoor");
  Task& task = *lt.task;
  const TaskInfo& info = task.info();
  Rng rng(5, Stream::kTest);
  task.restart();
  task.reset(rng);
  SceneRenderer renderer(*lt.scene, task, small_options());
  const double range = lt.scene->param("indoor_laser_range", 3.5);
  std::vector<float> obs(info.nobs);
  std::vector<unsigned char> rgb(kWidth * kHeight * 3);
  int nrays = 0;
  for (const auto& name : info.obs_names) nrays += name.rfind("laser_", 0) == 0;
  REQUIRE(nrays == 19);  // model/indoor.xml
  const int site = mj_name2id(task.model(), mjOBJ_SITE, "laser");
  REQUIRE(site >= 0);
  int hits = 0;
  for (int step = 0; step < 8; ++step) {
    // turn left and right so the rays sweep over walls and obstacles
    if (task.step(Action::discrete(step < 4 ? 0 : info.nact - 1)).terminal != Terminal::kNone)
      break;
    renderer.capture(task, false);
    renderer.render(1.0, 0.0, nullptr, rgb.data());  // alpha 1: exactly the task's state
    task.observe(obs.data());
    // the drawn rays, in order: a line from the laser site to the hit (or max range), then a
    // sphere at the end when something was hit within range
    std::vector<const Decoration*> rays;
    for (const Decoration& g : renderer.decorations())
      if (g.type == mjGEOM_LINE) rays.push_back(&g);
    REQUIRE(static_cast<int>(rays.size()) == nrays);
    int dots = 0;
    for (const Decoration& g : renderer.decorations()) dots += g.type == mjGEOM_SPHERE;
    const double* origin = task.data()->site_xpos + 3 * site;
    int within = 0;
    for (int i = 0; i < nrays; ++i) {
      INFO("step " << step << " ray " << i);
      const Decoration& ray = *rays[i];
      REQUIRE(ray.connector);
      for (int k = 0; k < 3; ++k) CHECK(ray.from[k] == Approx(origin[k]).margin(1e-12));
      CHECK(ray.to[2] == Approx(origin[2]).margin(1e-12));  // level with the floor
      const double length = std::hypot(ray.to[0] - ray.from[0], ray.to[1] - ray.from[1]);
      // the observation is range-normalised float: equal within float rounding
      CHECK(length / range == Approx(obs[i]).margin(1e-5));
      // red and opaque to a hit, faint at max range (sim/tasks/indoor/indoor.cc)
      CHECK(ray.rgba[3] == (obs[i] < 1.0f ? 0.9f : 0.35f));
      within += obs[i] < 1.0f;
    }
    CHECK(dots == within);
    hits += within;
  }
  CHECK(hits > 0);  // the check compared real hits, not only max-range rays
}

TEST_CASE("ffmpeg writes an H.264 MP4 of the right size and frame count, upright", "[video]") {
  const test::TempRoot tmp;  // removed even when a check fails
  const std::string dir = tmp.path;
  const std::string path = dir + "/frames.mp4";
  {
    VideoWriter writer(path, kWidth, kHeight, 30);
    CHECK(writer.temp_path() == dir + "/frames.tmp.mp4");
    std::vector<unsigned char> rgb(kWidth * kHeight * 3);
    for (int f = 0; f < 10; ++f) {
      // rows bottom-up: the first (bottom) half red, the top half blue, a moving bar in green
      for (int r = 0; r < kHeight; ++r)
        for (int c = 0; c < kWidth; ++c) {
          unsigned char* p = rgb.data() + 3 * (r * kWidth + c);
          const bool bar = c >= 10 * f && c < 10 * f + 8;
          p[0] = r < kHeight / 2 ? 220 : 20;
          p[1] = bar ? 200 : 20;
          p[2] = r < kHeight / 2 ? 20 : 220;
        }
      writer.write(rgb.data());
    }
    CHECK(!file_exists(path));  // nothing under the final name before finish()
    writer.finish();
    CHECK(writer.frames() == 10);
  }
  CHECK(file_exists(path));
  CHECK(!file_exists(dir + "/frames.tmp.mp4"));
  CHECK(probe(path) == "h264,160,120,10");
  // decoded, the top row is the buffer's last (blue) and the bottom row its first (red)
  const std::string top = run("ffmpeg -v error -i '" + path + "' -vf 'format=rgb24,crop=iw:1:0:0' -vframes 1 "
                              "-f rawvideo -pix_fmt rgb24 - | od -An -tu1 -N3");
  const std::string bottom = run("ffmpeg -v error -i '" + path + "' -vf 'format=rgb24,crop=iw:1:0:ih-1' "
                                 "-vframes 1 -f rawvideo -pix_fmt rgb24 - | od -An -tu1 -N3");
  int tr = 0, tg = 0, tb = 0, br = 0, bg = 0, bb = 0;
  REQUIRE(std::sscanf(top.c_str(), "%d %d %d", &tr, &tg, &tb) == 3);
  REQUIRE(std::sscanf(bottom.c_str(), "%d %d %d", &br, &bg, &bb) == 3);
  INFO("top " << top << ", bottom " << bottom);
  CHECK(tb > tr + 100);  // blue on top
  CHECK(br > bb + 100);  // red at the bottom
}

TEST_CASE("a missing or failing ffmpeg is a clear error and leaves no file", "[video]") {
  const test::TempRoot tmp;
  const std::string dir = tmp.path;
  SECTION("missing") {
    const std::string path = dir + "/missing.mp4";
    {
      ScopedPath empty("");
      CHECK(find_executable("ffmpeg").empty());
      CHECK_THROWS_WITH(VideoWriter(path, kWidth, kHeight, 30),
                        "ffmpeg not found: install it with scripts/install-deps.sh");
      LoadedTask lt = load_task("indoor");
      ConstantPolicy policy = idle_policy(lt.task->info());
      CHECK_THROWS_WITH(render_episodes(task_spec("indoor"), lt.scene, policy, 1, 1, path,
                                        small_options(), "test"),
                        Catch::Contains("ffmpeg not found"));
    }
    CHECK(!file_exists(path));
    CHECK(!file_exists(dir + "/missing.tmp.mp4"));
    CHECK(!find_executable("ffmpeg").empty());  // PATH is back
  }
  SECTION("failing") {
    // ffmpeg cannot create its output in a folder that does not exist
    const std::string path = dir + "/no_such_folder/out.mp4";
    std::vector<unsigned char> rgb(kWidth * kHeight * 3, 128);
    bool threw = false;
    try {
      VideoWriter writer(path, kWidth, kHeight, 30);
      for (int f = 0; f < 30; ++f) writer.write(rgb.data());
      writer.finish();
    } catch (const Error& e) {
      threw = true;
      const std::string what = e.what();
      INFO(what);
      CHECK(what.find("ffmpeg failed") != std::string::npos);
      CHECK(what.find("No such file or directory") != std::string::npos);  // ffmpeg's own words
    }
    CHECK(threw);
    CHECK(!file_exists(path));
    CHECK(!file_exists(dir + "/no_such_folder/out.tmp.mp4"));
  }
  // neither failure left anything in the folder, not even an empty one
  CHECK(list_folder(dir).empty());
}

TEST_CASE("render_episodes makes one video of the episodes its seed defines", "[video]") {
  const test::TempRoot tmp;
  const std::string dir = tmp.path;
  for (const TaskSpec& spec : task_specs()) {
    DYNAMIC_SECTION(spec.name) {
      LoadedTask lt = load_task(spec.name);
      const TaskInfo& info = lt.task->info();
      ConstantPolicy policy = idle_policy(info);
      VideoOptions o = small_options();
      o.speed = 20.0;  // 20 simulated seconds per video second at 5 fps: few frames, a fast test
      o.fps = 5;
      const std::string path = dir + "/" + spec.name + ".mp4";
      // indoor's episodes are short (a collision); one 100-step aquatic episode is enough
      const int episodes = info.discrete ? 2 : 1;
      const uint64_t seed = 9;
      const std::vector<RenderedEpisode> rendered =
          render_episodes(spec, lt.scene, policy, episodes, seed, path, o, "const");
      REQUIRE(static_cast<int>(rendered.size()) == episodes);
      int frames = 0;
      for (const RenderedEpisode& e : rendered) {
        CHECK(e.success == (e.terminal == Terminal::kSuccess));
        // the start frame, one per speed/fps simulated seconds, the end hold
        const int expected = 1 + static_cast<int>(std::floor(e.steps * info.control_dt * o.fps /
                                                              o.speed + 1e-9)) +
                             static_cast<int>(std::lround(kEndHoldSeconds * o.fps));
        CHECK(e.frames == expected);
        frames += e.frames;
      }
      CHECK(probe(path) == "h264,160,120," + std::to_string(frames));

      // the same episodes without video: restart, reset from the documented key, act greedily
      Task& task = *lt.task;
      std::vector<float> obs(info.nobs), values(std::max(1, info.nact));
      for (int e = 0; e < episodes; ++e) {
        Rng rng(seed, Stream::kEvaluation, kVideoEpisodeKey, e);
        task.restart();
        task.reset(rng);
        int steps = 0;
        double reward = 0.0;
        Terminal terminal = Terminal::kNone;
        while (terminal == Terminal::kNone) {
          task.observe(obs.data());
          int index = 0;
          policy.act(obs.data(), &index, values.data());
          const StepResult s =
              task.step(info.discrete ? Action::discrete(index) : Action::continuous(values.data()));
          ++steps;
          reward += s.reward;
          terminal = s.terminal;
        }
        INFO("episode " << e);
        CHECK(rendered[e].steps == steps);
        CHECK(rendered[e].reward == reward);
        CHECK(rendered[e].terminal == terminal);
      }
    }
  }
}

TEST_CASE("video options beyond the scene's limits are usage errors", "[video]") {
  LoadedTask lt = load_task("indoor");
  const mjModel* m = lt.scene->model();
  VideoOptions o;
  CHECK_NOTHROW(validate_video_options(o, m));
  o.width = m->vis.global.offwidth + 2;
  CHECK_THROWS_AS(validate_video_options(o, m), UsageError);
  CHECK_THROWS_WITH(validate_video_options(o, m), Catch::Contains("off-screen buffer 1280x720"));
  o = VideoOptions();
  o.height = 481;
  CHECK_THROWS_WITH(validate_video_options(o, m), Catch::Contains("even"));
  o = VideoOptions();
  o.fps = 0;
  CHECK_THROWS_AS(validate_video_options(o, m), UsageError);
  o = VideoOptions();
  o.camera = "nope";
  CHECK_THROWS_WITH(validate_video_options(o, m),
                    Catch::Contains("unknown camera 'nope'") && Catch::Contains("overview"));
  o.camera = "overview";
  CHECK_NOTHROW(validate_video_options(o, m));
}

TEST_CASE("train --video-every makes videos without changing the training's results", "[video]") {
  test::TempRoot tmp;
  // a tiny aquatic gppo run: rollouts, PPO updates and genetic evaluations all happen within
  // the 6 episodes, and a video is rendered after episodes 3 and 6
  TrainOptions plain = test::tiny_run("aquatic", "gppo", 6, tmp.path + "/plain");
  TrainOptions filmed = test::tiny_run("aquatic", "gppo", 6, tmp.path + "/filmed");
  filmed.video_every = 3;
  VideoOptions small;
  small.width = 160;
  small.height = 120;
  small.fps = 10;
  const std::unique_ptr<EpisodeVideos> videos = make_episode_videos(small);
  filmed.videos = videos.get();
  const TrainResult a = train(plain);
  const TrainResult b = train(filmed);
  CHECK(test::csv_rows(a.folder + "/episodes.csv") == test::csv_rows(b.folder + "/episodes.csv"));
  CHECK(test::csv_rows(a.folder + "/genetic.csv") == test::csv_rows(b.folder + "/genetic.csv"));
  CHECK(read_file(a.folder + "/checkpoints/final.ckpt") ==
        read_file(b.folder + "/checkpoints/final.ckpt"));
  CHECK_FALSE(path_exists(a.folder + "/videos"));
  for (int k : {3, 6}) {
    const std::string video = b.folder + "/videos/episode_" + std::to_string(k) + ".mp4";
    INFO(video);
    CHECK(path_exists(video));
    CHECK(read_file(video).size() > 1000);
  }
}
