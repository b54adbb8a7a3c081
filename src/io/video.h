// headless episode videos: an OSMesa off-screen renderer of a task's scene and an ffmpeg pipe
// that turns its frames into an H.264 MP4.
//
//   render_episodes()  greedy episodes of a policy on a fresh task, one MP4 (superl render,
//                      trainer --video-every)
//   SceneRenderer      one OSMesa context + MuJoCo scene for one task; draws what the task's
//                      rendering hooks (sim/task.h, sim/render_hooks.h) describe
//   VideoWriter        rgb24 frames into `ffmpeg ... -c:v libx264 -pix_fmt yuv420p`; the file
//                      appears under its final name only when ffmpeg succeeded
//
// timing: frames are taken at fixed simulated times, `speed` simulated seconds per video second
// (1: real time), not one per control step: the control period (0.1 s indoor, 0.2 s aquatic)
// is too coarse for smooth motion and waves. A frame between two control steps shows the state
// interpolated between them (positions linearly, orientations by normalised quaternion
// interpolation) and the task's render clock interpolated linearly (aquatic: the waves at the
// frame's exact time). Each episode ends with its last state held for kEndHoldSeconds under an
// outcome label.
//
// what is drawn: the scene's own geoms and lights, then what the task adds through its hooks:
// model state outside qpos/mocap refreshed each frame (aquatic: the wave height field, its
// water texture as a one-cell grid) and decorations (indoor: the laser rays as the task
// scans them). The renderer knows no task. Fast by default: llvmpipe renders on the CPU, about
// 60 ms per 640x480 frame without multisampling and reflections (high_quality: ~3x that).
//
// OSMesa contexts are per thread: make, use and destroy a SceneRenderer in one thread, one at a
// time, never inside the parallel training rollouts.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "rl/learner.h"
#include "run/trainer.h"
#include "sim/registry.h"

namespace superl {

constexpr double kEndHoldSeconds = 0.5;  // the final state stays on screen this long

struct VideoOptions {
  int width = 640;       // pixels, even (H.264 4:2:0), at most the scene's offwidth
  int height = 480;      // pixels, even, at most the scene's offheight
  int fps = 30;          // video frames per second
  double speed = 1.0;    // simulated seconds per video second
  std::string camera;    // "" or "follow": a free camera keeping robot and target in view;
                         // otherwise the name of a camera of the scene (e.g. "overview")
  bool overlay = true;   // text: algo, episode, step, reward, outcome
  bool high_quality = false;  // the scene's own multisampling, shadow map and reflections
                              // (about 3x slower in software rendering); false: none of those,
                              // shadow map at most 2048 texels
};

// throws UsageError naming the option and the limit (size vs. the scene's <visual><global
// offwidth offheight>, odd sizes, fps, speed, unknown camera names)
void validate_video_options(const VideoOptions& options, const mjModel* m);

// the path of an executable found in $PATH, or "" when there is none
std::string find_executable(const std::string& name);
// the ffmpeg executable; throws superl::Error "ffmpeg not found: install it with
// scripts/install-deps.sh"
std::string find_ffmpeg();

// rgb24 frames -> MP4 through an ffmpeg child process. Frames are written to OUT.tmp.mp4 (OUT
// without .mp4), renamed to OUT by finish() only when ffmpeg exited 0; on any failure, or when
// destroyed without finish(), ffmpeg is stopped and the temporary file removed.
class VideoWriter {
 public:
  // starts ffmpeg; throws superl::Error when it is missing or cannot start
  VideoWriter(const std::string& path, int width, int height, int fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // one frame: (height, width, 3) rgb, rows bottom-up as mjr_readPixels gives them (ffmpeg's
  // vflip turns them the right way up); throws "ffmpeg failed writing OUT: <its stderr>" if
  // it died
  void write(const unsigned char* rgb);
  // waits for ffmpeg, then renames the file; throws "ffmpeg failed writing OUT: <its stderr>"
  void finish();
  int frames() const { return frames_; }
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  [[noreturn]] void fail(const std::string& why);
  int wait_child();  // exit status; -1 when killed by a signal
  void abort_child();

  std::string path_, temp_path_;
  int width_, height_;
  int frames_ = 0;
  int pid_ = -1;
  int stdin_fd_ = -1;
  int stderr_fd_ = -1;
  std::string stderr_text_;
  struct Reader;
  std::unique_ptr<Reader> reader_;  // collects ffmpeg's stderr without blocking the frames
};

// text drawn over a frame
struct FrameOverlay {
  std::string algo;
  int episode = 0, episodes = 0;
  int step = 0;
  double reward = 0.0;
  std::string outcome;  // shown at the bottom when not empty ("success", "collision", ...)
};

// renders one task's scene off-screen. Reads the task's state (qpos, mocap, render clock) into
// a render-own mjData, so the task itself is never modified. The task must outlive the
// renderer's last render(): its const rendering hooks are called there.
class SceneRenderer {
 public:
  // makes the OSMesa context in the calling thread; throws superl::Error when OSMesa or MuJoCo's
  // renderer cannot start, UsageError for bad options (validate_video_options)
  SceneRenderer(const Scene& scene, const Task& task, const VideoOptions& options);
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // the task's current state becomes the "after" state; the previous "after" becomes "before".
  // new_episode: both become the current state and the camera snaps to it. Later frames call
  // this task's rendering hooks
  void capture(const Task& task, bool new_episode);
  // renders the state at fraction alpha in [0, 1] from "before" to "after" into rgb
  // (height, width, 3, rows bottom-up); frame_dt: video-frame step in simulated seconds (for
  // the camera's smoothing, 0 to snap)
  void render(double alpha, double frame_dt, const FrameOverlay* overlay, unsigned char* rgb);

  int width() const { return width_; }
  int height() const { return height_; }
  // the renderer's own model copy (tests read its refreshed wave height field)
  const mjModel* model() const { return model_; }
  // the task's decorations drawn in the last frame (tests: the indoor laser's rays)
  const std::vector<Decoration>& decorations() const { return decorations_; }

 private:
  struct Gl;
  void setup(const Scene& scene, const Task& task, const VideoOptions& options);
  void release();
  void make_current();
  void interpolate(double alpha);
  void update_camera(double frame_dt);
  void add_decoration(const Decoration& decoration);

  int width_, height_;
  bool high_quality_ = false;
  mjModel* model_ = nullptr;  // own copy: the task's hooks may rewrite it every frame
  mjData* data_ = nullptr;    // the interpolated state
  std::unique_ptr<Gl> gl_;
  const Task* task_ = nullptr;  // of the last capture: its rendering hooks

  // the "before" and "after" states: (nq), (nmocap, 3), (nmocap, 4), and the task's clock
  std::vector<double> qpos_[2], mocap_pos_[2], mocap_quat_[2];
  double clock_[2] = {0, 0};
  std::vector<char> quat_start_;  // (nq) 1 where a free/ball joint's quaternion begins

  // follow camera
  bool follow_ = true;
  int robot_body_ = -1;       // the task's robot_body(), else the scene's first free joint's
  double robot_radius_ = 0.1; // m, reach of its geoms
  bool has_target_ = false;    // the task is a NavigationTask: the overlay shows the distance
  double target_[2] = {0, 0};  // its target
  bool has_focus_ = false;     // the task's camera_focus(), kept in view with the robot
  double focus_[2] = {0, 0};
  double lookat_[3] = {0, 0, 0};
  double distance_ = 1.0;
  bool snap_camera_ = true;

  // per frame, kept to reuse their memory: the task's decorations, the height fields its
  // update_render_model() rewrote
  std::vector<Decoration> decorations_;
  std::vector<int> changed_hfields_;
};

struct RenderedEpisode {
  bool success = false;
  Terminal terminal = Terminal::kNone;
  int steps = 0;
  double reward = 0.0;
  int frames = 0;  // video frames of this episode (its hold included)
};

// runs `episodes` greedy episodes of `policy` on a task made for this call (training tasks are
// untouched) and writes them, one after the other, to out_mp4. Episode e (0-based) restarts the
// task and resets it with Rng(seed, Stream::kEvaluation, kVideoEpisodeKey, e): the same seed
// shows the same episodes, and no other stream is drawn from. label: the algo name for the
// overlay. Throws superl::Error (ffmpeg missing or failing, OSMesa) or UsageError (options);
// no file exists under out_mp4 unless the whole video was written.
constexpr uint64_t kVideoEpisodeKey = 1ull << 41;
std::vector<RenderedEpisode> render_episodes(const TaskSpec& spec,
                                             std::shared_ptr<const Scene> scene, Policy& policy,
                                             int episodes, uint64_t seed,
                                             const std::string& out_mp4,
                                             const VideoOptions& options,
                                             const std::string& label);

// the trainer's --video-every videos (run/trainer.h): one episode each, with `options`
std::unique_ptr<EpisodeVideos> make_episode_videos(const VideoOptions& options);

}  // namespace superl
