// headless episode videos (see video.h): OSMesa + MuJoCo's renderer -> ffmpeg -> MP4
#include "io/video.h"

#include <GL/osmesa.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "core/error.h"
#include "nn/mlp.h"

extern char** environ;

namespace superl {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
// the follow camera eases towards its goal with this time constant (simulated seconds)
constexpr double kCameraTau = 0.6;
// abstract-scene room beyond the model's own geoms: the task's decorations
constexpr int kExtraGeoms = 1000;
// the frame height at which a decoration's line width is its width in pixels
constexpr double kLineReferenceRows = 240.0;
// the shadow map side (texels) of fast renders
constexpr int kFastShadowSize = 2048;

std::string errno_text(int e) { return std::strerror(e); }

// the file name ffmpeg writes: OUT.tmp.mp4 for OUT.mp4 (OUT.tmp.mp4 beside any other name)
std::string temp_name(const std::string& path) {
  const std::string ext = ".mp4";
  if (path.size() > ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0)
    return path.substr(0, path.size() - ext.size()) + ".tmp.mp4";
  return path + ".tmp.mp4";
}

// blocks SIGPIPE in this thread while frames go down the pipe, so a dead ffmpeg gives EPIPE
// instead of killing superl; a SIGPIPE raised meanwhile is consumed before unblocking
class SigpipeGuard {
 public:
  SigpipeGuard() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_, &old_);
  }
  ~SigpipeGuard() {
    sigset_t pending;
    sigpending(&pending);
    if (sigismember(&pending, SIGPIPE)) {
      const timespec zero = {0, 0};
      while (sigtimedwait(&pipe_, nullptr, &zero) > 0) {
      }
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }

 private:
  sigset_t pipe_, old_;
};

// the first free joint's body: the robot in every navigation scene (for tasks that do not
// name theirs)
int find_robot_body(const mjModel* m) {
  for (int j = 0; j < m->njnt; ++j)
    if (m->jnt_type[j] == mjJNT_FREE) return m->jnt_bodyid[j];
  return -1;
}

void nlerp_quat(double* out, const double* a, const double* b, double alpha) {
  // the shorter way round: q and -q are the same rotation
  const double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  const double sb = dot < 0.0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) out[i] = (1.0 - alpha) * a[i] + alpha * sb * b[i];
  const double n = std::sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
  if (n > 0.0)
    for (int i = 0; i < 4; ++i) out[i] /= n;
  else
    std::copy(b, b + 4, out);
}

std::string camera_names(const mjModel* m) {
  std::string out = "follow";
  for (int i = 0; i < m->ncam; ++i)
    if (const char* name = mj_id2name(m, mjOBJ_CAMERA, i)) out += std::string(", ") + name;
  return out;
}

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

// --- options --------------------------------------------------------------------------------

void validate_video_options(const VideoOptions& o, const mjModel* m) {
  const std::string size = std::to_string(o.width) + "x" + std::to_string(o.height);
  if (o.width <= 0 || o.height <= 0)
    throw UsageError("video size " + size + ": width and height must be positive");
  if (o.width % 2 || o.height % 2)
    throw UsageError("video size " + size + ": width and height must be even (H.264 4:2:0)");
  if (o.width > m->vis.global.offwidth || o.height > m->vis.global.offheight)
    throw UsageError("video size " + size + " exceeds the scene's off-screen buffer " +
                     std::to_string(m->vis.global.offwidth) + "x" +
                     std::to_string(m->vis.global.offheight) +
                     " (<visual><global offwidth offheight>)");
  if (o.fps <= 0 || o.fps > 240)
    throw UsageError("video fps " + std::to_string(o.fps) + ": must be in [1, 240]");
  if (!(o.speed > 0.0 && o.speed <= 100.0))
    throw UsageError("video speed " + format_number(o.speed) + ": must be in (0, 100]");
  if (!o.camera.empty() && o.camera != "follow" && mj_name2id(m, mjOBJ_CAMERA, o.camera.c_str()) < 0)
    throw UsageError("unknown camera '" + o.camera + "' (valid: " + camera_names(m) + ")");
}

// --- ffmpeg ---------------------------------------------------------------------------------

std::string find_executable(const std::string& name) {
  if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : "";
  const char* path = std::getenv("PATH");
  if (!path) return "";
  const std::string all = path;
  size_t begin = 0;
  while (begin <= all.size()) {
    size_t end = all.find(':', begin);
    if (end == std::string::npos) end = all.size();
    const std::string dir = all.substr(begin, end - begin);
    if (!dir.empty()) {
      const std::string file = dir + "/" + name;
      struct stat st;
      if (stat(file.c_str(), &st) == 0 && S_ISREG(st.st_mode) && access(file.c_str(), X_OK) == 0)
        return file;
    }
    begin = end + 1;
  }
  return "";
}

std::string find_ffmpeg() {
  std::string exe = find_executable("ffmpeg");
  if (exe.empty()) throw Error("ffmpeg not found: install it with scripts/install-deps.sh");
  return exe;
}

// ffmpeg's stderr, read by a thread so that a chatty ffmpeg never blocks on a full pipe
struct VideoWriter::Reader {
  std::thread thread;
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, int fps)
    : path_(path), temp_path_(temp_name(path)), width_(width), height_(height) {
  SUPERL_CHECK(width > 0 && height > 0 && fps > 0, "video size and fps are positive");
  const std::string exe = find_ffmpeg();
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  const std::string rate = std::to_string(fps);
  std::vector<std::string> args = {exe, "-y", "-loglevel", "error", "-f", "rawvideo",
                                   "-pix_fmt", "rgb24", "-s", size, "-r", rate, "-i", "-",
                                   "-vf", "vflip", "-c:v", "libx264", "-pix_fmt", "yuv420p",
                                   "-movflags", "+faststart", "-f", "mp4", temp_path_};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(&a[0]);
  argv.push_back(nullptr);

  int in[2], err[2];
  if (pipe2(in, O_CLOEXEC) != 0) throw Error("cannot start ffmpeg: pipe: " + errno_text(errno));
  if (pipe2(err, O_CLOEXEC) != 0) {
    close(in[0]);
    close(in[1]);
    throw Error("cannot start ffmpeg: pipe: " + errno_text(errno));
  }
  // the child: frames on stdin, stdout discarded, stderr to us; default signal handling and an
  // empty mask whatever this thread has blocked
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in[0], 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, err[1], 2);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  close(in[0]);
  close(err[1]);
  if (rc != 0) {
    close(in[1]);
    close(err[0]);
    throw Error("cannot start ffmpeg (" + exe + "): " + errno_text(rc));
  }
  pid_ = pid;
  stdin_fd_ = in[1];
  stderr_fd_ = err[0];
  try {
    reader_ = std::make_unique<Reader>();
    reader_->thread = std::thread([this] {
      char buf[4096];
      for (;;) {
        const ssize_t n = read(stderr_fd_, buf, sizeof buf);
        if (n > 0) {
          if (stderr_text_.size() < 65536) stderr_text_.append(buf, n);
        } else if (n == 0 || errno != EINTR) {
          break;
        }
      }
    });
  } catch (...) {
    abort_child();
    throw;
  }
}

VideoWriter::~VideoWriter() {
  if (pid_ > 0) abort_child();
}

int VideoWriter::wait_child() {
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  if (reader_ && reader_->thread.joinable()) reader_->thread.join();
  if (stderr_fd_ >= 0) close(stderr_fd_);
  stderr_fd_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void VideoWriter::abort_child() {
  if (stdin_fd_ >= 0) close(stdin_fd_);
  stdin_fd_ = -1;
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    wait_child();
  }
  unlink(temp_path_.c_str());
}

void VideoWriter::fail(const std::string& why) {
  // close stdin first: ffmpeg then ends, and its stderr is complete
  if (stdin_fd_ >= 0) close(stdin_fd_);
  stdin_fd_ = -1;
  if (pid_ > 0) wait_child();
  unlink(temp_path_.c_str());
  std::string text = stderr_text_;
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  throw Error("ffmpeg failed writing " + path_ + ": " + (text.empty() ? why : text));
}

void VideoWriter::write(const unsigned char* rgb) {
  SUPERL_CHECK(stdin_fd_ >= 0, "video writer is open");
  const size_t bytes = static_cast<size_t>(width_) * height_ * 3;
  size_t done = 0;
  SigpipeGuard guard;
  while (done < bytes) {
    const ssize_t n = ::write(stdin_fd_, rgb + done, bytes - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(errno == EPIPE ? "it exited while reading frames" : errno_text(errno));
    done += static_cast<size_t>(n);
  }
  ++frames_;
}

void VideoWriter::finish() {
  SUPERL_CHECK(stdin_fd_ >= 0, "video writer is open");
  close(stdin_fd_);
  stdin_fd_ = -1;
  const int status = wait_child();
  if (status != 0)
    fail(status < 0 ? "killed by a signal" : "exit status " + std::to_string(status));
  struct stat st;
  if (stat(temp_path_.c_str(), &st) != 0 || st.st_size == 0)
    fail("it wrote no file " + temp_path_);
  // on disk before it gets its final name, so a crash never leaves an empty OUT.mp4
  const int fd = open(temp_path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    fsync(fd);
    close(fd);
  }
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    unlink(temp_path_.c_str());
    throw Error("cannot rename " + temp_path_ + " to " + path_ + ": " + errno_text(e));
  }
}

// --- renderer -------------------------------------------------------------------------------

struct SceneRenderer::Gl {
  OSMesaContext context = nullptr;
  std::vector<unsigned char> buffer;  // OSMesa's window buffer; MuJoCo draws into its own FBO
  mjvScene scene;
  mjrContext context_mj;
  mjvOption option;
  mjvCamera camera;
  bool scene_made = false, context_made = false;
};

SceneRenderer::SceneRenderer(const Scene& scene, const Task& task, const VideoOptions& options)
    : width_(options.width), height_(options.height), gl_(std::make_unique<Gl>()) {
  try {
    setup(scene, task, options);
  } catch (...) {
    release();
    throw;
  }
}

void SceneRenderer::setup(const Scene& scene, const Task& task, const VideoOptions& options) {
  install_mujoco_handlers();
  const mjModel* source = task.model();
  validate_video_options(options, source);
  model_ = mj_copyModel(nullptr, source);
  data_ = mj_makeData(model_);
  if (!model_ || !data_) throw Error("cannot allocate the renderer's copy of scene " + scene.path());
  high_quality_ = options.high_quality;
  if (!high_quality_) {
    // OSMesa renders on the CPU (llvmpipe): multisampling doubles the cost of a frame and a
    // large shadow map adds half of it again, for little a video viewer would notice
    model_->vis.quality.offsamples = 0;
    model_->vis.quality.shadowsize = std::min(model_->vis.quality.shadowsize, kFastShadowSize);
  }

  // where the joints' quaternions are, for interpolation
  quat_start_.assign(model_->nq, 0);
  for (int j = 0; j < model_->njnt; ++j) {
    const int adr = model_->jnt_qposadr[j];
    if (model_->jnt_type[j] == mjJNT_FREE) quat_start_[adr + 3] = 1;
    if (model_->jnt_type[j] == mjJNT_BALL) quat_start_[adr] = 1;
  }

  // the robot: what the follow camera keeps in view with the task's focus
  robot_body_ = task.robot_body();
  if (robot_body_ < 0 || robot_body_ >= model_->nbody) robot_body_ = find_robot_body(model_);
  // the camera asked for, else the task's own (the locomotion scenes' torso-tracking camera),
  // else the follow camera
  const std::string camera = options.camera.empty() ? task.video_camera() : options.camera;
  follow_ = camera.empty() || camera == "follow";
  if (follow_ && robot_body_ < 0)
    throw UsageError("scene " + scene.path() + " has no free body to follow; choose a camera (" +
                     camera_names(model_) + ")");
  mju_copy(data_->qpos, task.data()->qpos, model_->nq);
  if (model_->nmocap) {
    mju_copy(data_->mocap_pos, task.data()->mocap_pos, 3 * model_->nmocap);
    mju_copy(data_->mocap_quat, task.data()->mocap_quat, 4 * model_->nmocap);
  }
  mj_kinematics(model_, data_);
  if (robot_body_ >= 0) {
    const double* origin = data_->xpos + 3 * robot_body_;
    robot_radius_ = 0.05;
    for (int g = 0; g < model_->ngeom; ++g) {
      if (model_->body_rootid[model_->geom_bodyid[g]] != robot_body_) continue;
      const double* p = data_->geom_xpos + 3 * g;
      robot_radius_ = std::max(robot_radius_, std::hypot(p[0] - origin[0], p[1] - origin[1]) +
                                                  model_->geom_rbound[g]);
    }
  }

  // the task's changes to the model copy, before mjr_makeContext uploads its textures
  task.prepare_render_model(model_);

  // OpenGL: an OSMesa context current in this thread, then MuJoCo's off-screen buffer
  gl_->context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!gl_->context)
    throw Error("OSMesa: cannot create an off-screen OpenGL context (libosmesa6 installed?)");
  gl_->buffer.assign(static_cast<size_t>(width_) * height_ * 4, 0);
  make_current();
  mjv_defaultScene(&gl_->scene);
  mjr_defaultContext(&gl_->context_mj);
  mjv_defaultOption(&gl_->option);
  mjv_defaultCamera(&gl_->camera);
  mjv_makeScene(model_, &gl_->scene, model_->ngeom + kExtraGeoms);
  gl_->scene_made = true;
  // planar reflections draw the scene twice
  if (!high_quality_) gl_->scene.flags[mjRND_REFLECTION] = 0;
  const int fontscale = height_ >= 600 ? mjFONTSCALE_150 : height_ >= 360 ? mjFONTSCALE_100
                                                                          : mjFONTSCALE_50;
  mjr_makeContext(model_, &gl_->context_mj, fontscale);
  gl_->context_made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &gl_->context_mj);
  if (gl_->context_mj.currentBuffer != mjFB_OFFSCREEN)
    throw Error("MuJoCo's off-screen framebuffer is not available under OSMesa");
  if (width_ > gl_->context_mj.offWidth || height_ > gl_->context_mj.offHeight)
    throw UsageError("video size exceeds the off-screen buffer " +
                     std::to_string(gl_->context_mj.offWidth) + "x" +
                     std::to_string(gl_->context_mj.offHeight));

  // what is drawn: no sites (thruster markers, the laser origin), the scene's geom groups
  for (auto& g : gl_->option.sitegroup) g = 0;
  if (follow_) {
    gl_->camera.type = mjCAMERA_FREE;
    gl_->camera.azimuth = model_->vis.global.azimuth;
    gl_->camera.elevation = model_->vis.global.elevation;
  } else {
    gl_->camera.type = mjCAMERA_FIXED;
    gl_->camera.fixedcamid = mj_name2id(model_, mjOBJ_CAMERA, camera.c_str());
    SUPERL_CHECK(gl_->camera.fixedcamid >= 0, "a video camera the scene lacks");
  }

  for (int k = 0; k < 2; ++k) {
    qpos_[k].assign(model_->nq, 0.0);
    mocap_pos_[k].assign(3 * model_->nmocap, 0.0);
    mocap_quat_[k].assign(4 * model_->nmocap, 0.0);
  }
  capture(task, true);
}

SceneRenderer::~SceneRenderer() { release(); }

void SceneRenderer::release() {
  if (gl_) {
    // GL objects are freed in their own context (never throws: called by the destructor)
    if (gl_->context)
      OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, width_, height_);
    if (gl_->context_made) mjr_freeContext(&gl_->context_mj);
    if (gl_->scene_made) mjv_freeScene(&gl_->scene);
    if (gl_->context) OSMesaDestroyContext(gl_->context);
    gl_->context = nullptr;
    gl_->context_made = gl_->scene_made = false;
  }
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
  data_ = nullptr;
  model_ = nullptr;
}

void SceneRenderer::make_current() {
  if (!OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, width_, height_))
    throw Error("OSMesa: cannot make the off-screen context current");
}

void SceneRenderer::capture(const Task& task, bool new_episode) {
  const mjData* d = task.data();
  const int nmocap = model_->nmocap;
  if (new_episode) snap_camera_ = true;
  std::swap(qpos_[0], qpos_[1]);
  std::swap(mocap_pos_[0], mocap_pos_[1]);
  std::swap(mocap_quat_[0], mocap_quat_[1]);
  std::swap(clock_[0], clock_[1]);
  std::copy(d->qpos, d->qpos + model_->nq, qpos_[1].begin());
  std::copy(d->mocap_pos, d->mocap_pos + 3 * nmocap, mocap_pos_[1].begin());
  std::copy(d->mocap_quat, d->mocap_quat + 4 * nmocap, mocap_quat_[1].begin());
  clock_[1] = task.render_clock();
  if (new_episode) {
    qpos_[0] = qpos_[1];
    mocap_pos_[0] = mocap_pos_[1];
    mocap_quat_[0] = mocap_quat_[1];
    clock_[0] = clock_[1];
  }
  task_ = &task;
  // the overlay's distance is to a navigation task's target; the camera asks camera_focus()
  const NavigationTask* nav = navigation(task);
  has_target_ = nav != nullptr;
  if (nav) nav->target_position(target_);
  has_focus_ = task.camera_focus(focus_);
}

void SceneRenderer::interpolate(double alpha) {
  alpha = std::min(1.0, std::max(0.0, alpha));
  const int nq = model_->nq;
  for (int i = 0; i < nq; ++i) {
    if (quat_start_[i]) {
      nlerp_quat(data_->qpos + i, &qpos_[0][i], &qpos_[1][i], alpha);
      i += 3;
    } else {
      data_->qpos[i] = (1.0 - alpha) * qpos_[0][i] + alpha * qpos_[1][i];
    }
  }
  for (int k = 0; k < model_->nmocap; ++k) {
    for (int i = 0; i < 3; ++i)
      data_->mocap_pos[3 * k + i] =
          (1.0 - alpha) * mocap_pos_[0][3 * k + i] + alpha * mocap_pos_[1][3 * k + i];
    nlerp_quat(data_->mocap_quat + 4 * k, &mocap_quat_[0][4 * k], &mocap_quat_[1][4 * k], alpha);
  }
  // positions of everything, cameras and lights: all the renderer reads (the centres of mass
  // place a camera that tracks one)
  mj_kinematics(model_, data_);
  mj_comPos(model_, data_);
  mj_camlight(model_, data_);

  // the task's own model state at the frame's clock (aquatic: the sea under the water geom
  // where it now is); height fields it rewrote go to the GPU again
  const double clock = (1.0 - alpha) * clock_[0] + alpha * clock_[1];
  changed_hfields_.clear();
  task_->update_render_model(model_, data_, clock, changed_hfields_);
  for (int h : changed_hfields_)
    if (h >= 0 && h < model_->nhfield) mjr_uploadHField(model_, &gl_->context_mj, h);
}

void SceneRenderer::update_camera(double frame_dt) {
  if (!follow_) return;
  // goal: the midpoint of robot and focus (the robot alone without one), far enough that
  // both fit the vertical field of view with a margin of a few robot sizes (conservative:
  // ignores the foreshortening)
  const double* robot = data_->xpos + 3 * robot_body_;
  const double focus[2] = {has_focus_ ? focus_[0] : robot[0], has_focus_ ? focus_[1] : robot[1]};
  const double goal[3] = {0.5 * (robot[0] + focus[0]), 0.5 * (robot[1] + focus[1]),
                          robot[2] + 0.5 * robot_radius_};
  const double separation = std::hypot(robot[0] - focus[0], robot[1] - focus[1]);
  const double half = 0.5 * separation + 2.0 * robot_radius_ + 0.1;
  const double fovy = model_->vis.global.fovy * kDegToRad;
  const double goal_distance = std::max(8.0 * robot_radius_ + 0.8, half / std::tan(0.5 * fovy));
  // ease towards the goal: first-order lag with time constant kCameraTau
  const double k = (snap_camera_ || frame_dt <= 0.0) ? 1.0 : 1.0 - std::exp(-frame_dt / kCameraTau);
  snap_camera_ = false;
  for (int i = 0; i < 3; ++i) lookat_[i] += k * (goal[i] - lookat_[i]);
  distance_ += k * (goal_distance - distance_);
  for (int i = 0; i < 3; ++i) gl_->camera.lookat[i] = lookat_[i];
  gl_->camera.distance = distance_;
}

void SceneRenderer::add_decoration(const Decoration& dec) {
  mjvScene& scn = gl_->scene;
  if (scn.ngeom >= scn.maxgeom) return;  // out of room: the rest of this frame's are dropped
  mjvGeom* g = scn.geoms + scn.ngeom++;
  if (dec.connector) {
    // lines keep their look at every frame height; other connectors are sized in metres
    const double width = dec.type == mjGEOM_LINE
                             ? std::max(1.0, dec.width * (height_ / kLineReferenceRows))
                             : dec.width;
    mjv_initGeom(g, dec.type, nullptr, nullptr, nullptr, dec.rgba);
    mjv_makeConnector(g, dec.type, width, dec.from[0], dec.from[1], dec.from[2], dec.to[0],
                      dec.to[1], dec.to[2]);
  } else {
    mjv_initGeom(g, dec.type, dec.size, dec.pos, dec.mat, dec.rgba);
  }
  g->category = mjCAT_DECOR;
  g->emission = dec.emission;
  g->specular = dec.specular;
}

void SceneRenderer::render(double alpha, double frame_dt, const FrameOverlay* overlay,
                           unsigned char* rgb) {
  make_current();  // another renderer of this thread may have taken over
  interpolate(alpha);
  update_camera(frame_dt);
  mjv_updateScene(model_, data_, &gl_->option, nullptr, &gl_->camera, mjCAT_ALL, &gl_->scene);
  decorations_.clear();
  task_->decorate(model_, data_, decorations_);
  for (const Decoration& decoration : decorations_) add_decoration(decoration);
  const mjrRect viewport = {0, 0, width_, height_};
  mjr_render(viewport, &gl_->scene, &gl_->context_mj);

  if (overlay) {
    char titles[256], values[256];
    const bool show_distance = robot_body_ >= 0 && has_target_;
    std::snprintf(titles, sizeof titles, "algo\nepisode\nstep\nreward%s",
                  show_distance ? "\ndistance" : "");
    int n = std::snprintf(values, sizeof values, "%s\n%d/%d\n%d\n%.2f", overlay->algo.c_str(),
                          overlay->episode, overlay->episodes, overlay->step, overlay->reward);
    if (show_distance && n > 0 && n < static_cast<int>(sizeof values)) {
      // robot to target in the frame shown (interpolated), not at the last control step
      const double* robot = data_->xpos + 3 * robot_body_;
      std::snprintf(values + n, sizeof values - n, "\n%.2f m",
                    std::hypot(robot[0] - target_[0], robot[1] - target_[1]));
    }
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, titles, values, &gl_->context_mj);
    if (!overlay->outcome.empty())
      mjr_overlay(mjFONT_BIG, mjGRID_BOTTOMLEFT, viewport, overlay->outcome.c_str(), nullptr,
                  &gl_->context_mj);
  }
  mjr_readPixels(rgb, nullptr, viewport, &gl_->context_mj);
}

// --- episodes -------------------------------------------------------------------------------

std::vector<RenderedEpisode> render_episodes(const TaskSpec& spec,
                                             std::shared_ptr<const Scene> scene, Policy& policy,
                                             int episodes, uint64_t seed,
                                             const std::string& out_mp4,
                                             const VideoOptions& options,
                                             const std::string& label) {
  if (episodes <= 0)
    throw UsageError("video episodes must be positive (got " + std::to_string(episodes) + ")");
  validate_video_options(options, scene->model());
  find_ffmpeg();  // before any rendering: a missing ffmpeg is the first thing to hear about
  std::unique_ptr<Task> task = spec.make(scene);
  const TaskInfo& info = task->info();
  SceneRenderer renderer(*scene, *task, options);
  VideoWriter writer(out_mp4, options.width, options.height, options.fps);

  std::vector<unsigned char> rgb(static_cast<size_t>(options.width) * options.height * 3);
  RolloutScratch scratch(info);
  const double frame_dt = options.speed / options.fps;  // simulated seconds per frame
  const double dt = info.control_dt;
  const int hold_frames = static_cast<int>(std::lround(kEndHoldSeconds * options.fps));
  std::vector<RenderedEpisode> out;
  for (int e = 0; e < episodes; ++e) {
    Rng rng(seed, Stream::kEvaluation, kVideoEpisodeKey, static_cast<uint64_t>(e));
    task->restart();
    task->reset(rng);
    renderer.capture(*task, true);
    RenderedEpisode result;
    FrameOverlay text;
    text.algo = label;
    text.episode = e + 1;
    text.episodes = episodes;
    const int frames_before = writer.frames();
    // frame k shows simulated time k * frame_dt; step j covers (j dt, (j+1) dt]
    long frame = 0;
    renderer.render(1.0, 0.0, options.overlay ? &text : nullptr, rgb.data());
    writer.write(rgb.data());
    ++frame;
    // a diverged step (MuJoCo reset its mjData) is not shown: its state is not worth showing
    const EpisodeStats played = run_episode(
        *task, scratch,
        [&](const float* obs, int* index, float* values) { policy.act(obs, index, values); },
        [&](const Transition&, const StepResult& s) {
          ++result.steps;
          result.reward += s.reward;
          renderer.capture(*task, false);
          const double t0 = (result.steps - 1) * dt;
          text.step = result.steps;
          text.reward = result.reward;
          for (; frame * frame_dt <= result.steps * dt + 1e-9; ++frame) {
            renderer.render((frame * frame_dt - t0) / dt, frame_dt,
                            options.overlay ? &text : nullptr, rgb.data());
            writer.write(rgb.data());
          }
        });
    const Terminal terminal = played.terminal;
    text.outcome = terminal_name(terminal);
    for (int k = 0; k < hold_frames; ++k) {
      renderer.render(1.0, frame_dt, options.overlay ? &text : nullptr, rgb.data());
      writer.write(rgb.data());
    }
    result.terminal = terminal;
    result.success = terminal == Terminal::kSuccess;
    result.frames = writer.frames() - frames_before;
    out.push_back(result);
  }
  writer.finish();
  return out;
}

namespace {
class Mp4EpisodeVideos : public EpisodeVideos {
 public:
  explicit Mp4EpisodeVideos(const VideoOptions& o) : options_(o) {}
  void check(const Scene& scene) const override {
    validate_video_options(options_, scene.model());
    find_ffmpeg();
  }
  void render(const TaskSpec& spec, std::shared_ptr<const Scene> scene, Policy& policy,
              uint64_t seed, const std::string& path, const std::string& label) override {
    render_episodes(spec, std::move(scene), policy, 1, seed, path, options_, label);
  }

 private:
  VideoOptions options_;
};
}  // namespace

std::unique_ptr<EpisodeVideos> make_episode_videos(const VideoOptions& options) {
  return std::make_unique<Mp4EpisodeVideos>(options);
}

}  // namespace superl
