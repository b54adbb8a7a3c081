// what a task adds to a video frame, as plain data: no OpenGL and no mjvScene here, so a task
// describes its decorations and the renderer (io/video) draws them, knowing no task. This is
// mujoco_mpc's Task::ModifyScene(model, data, scene) split in two: the task computes, from the
// renderer's own (interpolated) model and data, and the renderer owns every drawing call.
//
// the Task hooks (sim/task.h) that use these, all const, thread-safe and no-ops by default:
//   prepare_render_model(m)        once, on the renderer's model copy before its textures
//                                  are uploaded (aquatic: the water's texture as a grid)
//   render_clock()                 the task's own clock, captured with every state and
//                                  interpolated between two captures (aquatic: the sea's time)
//   update_render_model(m, d, t, changed_hfields)
//                                  every frame, after the renderer's kinematics: state that is
//                                  not in qpos/mocap (aquatic: the wave height field at t)
//   decorate(m, d, out)            every frame: extra geoms (indoor: the laser rays)
//   robot_body(), camera_focus(xy) what the follow camera keeps in view
#pragma once
#include <mujoco/mujoco.h>

namespace superl {

// one extra geom of a frame: a solid at (pos, mat) of `size`, or a connector (line, capsule,
// arrow, ...) from `from` to `to` of `width`, in the colour rgba. Decorations are not part of
// the model: no ray or contact ever meets them.
struct Decoration {
  int type = mjGEOM_SPHERE;   // mjtGeom
  bool connector = false;     // true: from, to and width place it; false: size, pos and mat
  double size[3] = {0, 0, 0};  // geom: as the model's geom_size (m)
  double pos[3] = {0, 0, 0};   // geom: centre (world, m)
  double mat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // geom: orientation, row-major
  double from[3] = {0, 0, 0};  // connector: end points (world, m)
  double to[3] = {0, 0, 0};
  // connector: mjGEOM_LINE in pixels of a frame 240 rows high (the renderer scales it with the
  // frame's height, to at least one pixel, so lines look alike at every video size); any other
  // type in metres
  double width = 1.0;
  float rgba[4] = {1, 1, 1, 1};
  float emission = 0.6f;  // self-lit share of the colour: decorations stay visible in shade
  float specular = 0.2f;

  static Decoration solid(int type, const double size[3], const double pos[3],
                          const float rgba[4]) {
    Decoration g;
    g.type = type;
    for (int i = 0; i < 3; ++i) g.size[i] = size[i], g.pos[i] = pos[i];
    for (int i = 0; i < 4; ++i) g.rgba[i] = rgba[i];
    return g;
  }
  static Decoration segment(int type, double width, const double from[3], const double to[3],
                            const float rgba[4]) {
    Decoration g;
    g.type = type;
    g.connector = true;
    g.width = width;
    for (int i = 0; i < 3; ++i) g.from[i] = from[i], g.to[i] = to[i];
    for (int i = 0; i < 4; ++i) g.rgba[i] = rgba[i];
    return g;
  }
};

}  // namespace superl
