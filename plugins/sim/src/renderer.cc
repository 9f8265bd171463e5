#include "renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include <mimic/error.h>
#include <opencv2/imgproc.hpp>

#include "mesh.h"

namespace mimic::sim {

Eigen::Matrix4f View::ViewMatrix() const {
  const Eigen::Vector3f e = eye.cast<float>();
  const Eigen::Vector3f f = (target - eye).normalized().cast<float>();
  const Eigen::Vector3f s = f.cross(up.cast<float>()).normalized();
  const Eigen::Vector3f u = s.cross(f);
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(e);
  m(1, 3) = -u.dot(e);
  m(2, 3) = f.dot(e);
  return m;
}

Eigen::Matrix4f View::ProjectionMatrix() const {
  const float aspect = float(width) / float(height);
  const float t = 1.0f / std::tan(float(fov_y_deg * M_PI / 360.0));
  const float n = float(near_m), f = float(far_m);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = (f + n) / (n - f);
  p(2, 3) = 2 * f * n / (n - f);
  p(3, 2) = -1;
  return p;
}

bool View::Project(const Eigen::Vector3d& world, ImagePoint& out) const {
  const Eigen::Vector4d clip = (ProjectionMatrix() * ViewMatrix()).cast<double>() *
                               Eigen::Vector4d(world.x(), world.y(), world.z(), 1.0);
  if (clip.w() <= 1e-9) return false;
  const double x = clip.x() / clip.w(), y = clip.y() / clip.w();
  out.u = 0.5 * (x + 1.0);
  out.v = 0.5 * (1.0 - y);
  return out.u >= 0 && out.u <= 1 && out.v >= 0 && out.v <= 1;
}

double View::DepthOf(const Eigen::Vector3d& world) const {
  return (target - eye).normalized().dot(world - eye);
}

namespace {

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 mvp;
uniform mat4 model;
uniform mat3 normal_matrix;
out vec3 world_normal;
out vec3 world_position;
void main() {
  world_position = (model * vec4(position, 1.0)).xyz;
  world_normal = normal_matrix * normal;
  gl_Position = mvp * vec4(position, 1.0);
}
)";

const char* kFragmentShader = R"(#version 330 core
in vec3 world_normal;
in vec3 world_position;
uniform vec4 color;
uniform vec3 light_direction;
uniform vec3 eye;
out vec4 fragment;
void main() {
  vec3 n = normalize(world_normal);
  if (!gl_FrontFacing) n = -n;
  float diffuse = max(dot(n, -light_direction), 0.0);
  vec3 h = normalize(-light_direction + normalize(eye - world_position));
  float specular = 0.12 * pow(max(dot(n, h), 0.0), 32.0);
  fragment = vec4(color.rgb * (0.35 + 0.65 * diffuse) + specular, color.a);
}
)";

// One EGL display per process, initialised once.
EGLDisplay Display() {
  static EGLDisplay display = [] {
    auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (get_display == nullptr) throw Error("sim renderer: EGL has no eglGetPlatformDisplayEXT");
    EGLDisplay d = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    EGLint major = 0, minor = 0;
    if (d == EGL_NO_DISPLAY || !eglInitialize(d, &major, &minor)) {
      throw Error("sim renderer: no surfaceless EGL display (install libegl-mesa0 and "
                  "libgl1-mesa-dri); EGL error 0x" + std::to_string(eglGetError()));
    }
    return d;
  }();
  return display;
}

GLuint Compile(GLenum type, const char* source) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024];
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    throw Error(std::string("sim renderer: shader does not compile: ") + log);
  }
  return shader;
}

}  // namespace

struct Renderer::Gpu {
  EGLContext context = EGL_NO_CONTEXT;
  int width, height, samples;
  GLuint fbo = 0, color = 0, depth = 0;          // drawn into (multisampled if samples > 0)
  GLuint resolve_fbo = 0, resolve_color = 0, resolve_depth = 0;  // read from, when multisampled
  GLuint program = 0;
  GLint u_mvp, u_model, u_normal, u_color, u_light, u_eye;
  struct Buffers {
    GLuint vao = 0, vbo = 0, ebo = 0;
    GLsizei count = 0;
  };
  std::map<const Mesh*, Buffers> meshes;
  std::vector<std::shared_ptr<const Mesh>> keep;  // meshes stay alive while uploaded
  cv::Mat rgba;

  void MakeCurrent() const {
    if (!eglMakeCurrent(Display(), EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
      throw Error("sim renderer: eglMakeCurrent failed");
    }
  }

  const Buffers& Upload(const std::shared_ptr<const Mesh>& mesh) {
    auto it = meshes.find(mesh.get());
    if (it != meshes.end()) return it->second;
    Buffers b;
    std::vector<float> interleaved;
    interleaved.reserve(mesh->positions.size() * 6);
    for (size_t i = 0; i < mesh->positions.size(); ++i) {
      for (int k = 0; k < 3; ++k) interleaved.push_back(mesh->positions[i][k]);
      for (int k = 0; k < 3; ++k) interleaved.push_back(mesh->normals[i][k]);
    }
    glGenVertexArrays(1, &b.vao);
    glBindVertexArray(b.vao);
    glGenBuffers(1, &b.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, b.vbo);
    glBufferData(GL_ARRAY_BUFFER, interleaved.size() * sizeof(float), interleaved.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &b.ebo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, b.ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, mesh->indices.size() * sizeof(uint32_t), mesh->indices.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
    glBindVertexArray(0);
    b.count = static_cast<GLsizei>(mesh->indices.size());
    keep.push_back(mesh);
    return meshes.emplace(mesh.get(), b).first->second;
  }
};

Renderer::Renderer(int width, int height, int samples) : gpu_(std::make_unique<Gpu>()) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  Gpu& g = *gpu_;
  g.width = width;
  g.height = height;
  g.samples = samples;
  EGLDisplay display = Display();
  if (!eglBindAPI(EGL_OPENGL_API)) throw Error("sim renderer: EGL cannot bind the OpenGL API");
  const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                               EGL_CONTEXT_OPENGL_PROFILE_MASK,
                               EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  g.context = eglCreateContext(display, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
  if (g.context == EGL_NO_CONTEXT) {
    throw Error("sim renderer: no OpenGL 3.3 core context; EGL error 0x" + std::to_string(eglGetError()));
  }
  g.MakeCurrent();
  if (samples > 0) {
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    if (samples > max_samples) {
      throw Error("sim renderer: parameter 'msaa' is " + std::to_string(samples) + " but this OpenGL driver (" +
                  std::string(reinterpret_cast<const char*>(glGetString(GL_RENDERER))) + ") supports at most " +
                  std::to_string(max_samples) + " samples");
    }
  }

  auto make_target = [&](GLuint& fbo, GLuint& color, GLuint* depth, int s) {
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glGenRenderbuffers(1, &color);
    glBindRenderbuffer(GL_RENDERBUFFER, color);
    if (s > 0) glRenderbufferStorageMultisample(GL_RENDERBUFFER, s, GL_RGBA8, width, height);
    else glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    if (depth) {
      glGenRenderbuffers(1, depth);
      glBindRenderbuffer(GL_RENDERBUFFER, *depth);
      if (s > 0) glRenderbufferStorageMultisample(GL_RENDERBUFFER, s, GL_DEPTH_COMPONENT24, width, height);
      else glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, *depth);
    }
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw Error("sim renderer: the framebuffer is incomplete");
    }
  };
  make_target(g.fbo, g.color, &g.depth, samples);
  // The resolve target has a depth buffer too, so DepthAt works with MSAA.
  if (samples > 0) make_target(g.resolve_fbo, g.resolve_color, &g.resolve_depth, 0);

  const GLuint vs = Compile(GL_VERTEX_SHADER, kVertexShader);
  const GLuint fs = Compile(GL_FRAGMENT_SHADER, kFragmentShader);
  g.program = glCreateProgram();
  glAttachShader(g.program, vs);
  glAttachShader(g.program, fs);
  glLinkProgram(g.program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint linked = 0;
  glGetProgramiv(g.program, GL_LINK_STATUS, &linked);
  if (!linked) throw Error("sim renderer: shader program does not link");
  g.u_mvp = glGetUniformLocation(g.program, "mvp");
  g.u_model = glGetUniformLocation(g.program, "model");
  g.u_normal = glGetUniformLocation(g.program, "normal_matrix");
  g.u_color = glGetUniformLocation(g.program, "color");
  g.u_light = glGetUniformLocation(g.program, "light_direction");
  g.u_eye = glGetUniformLocation(g.program, "eye");
  g.rgba.create(height, width, CV_8UC4);
}

Renderer::~Renderer() {
  Gpu& g = *gpu_;
  if (g.context == EGL_NO_CONTEXT) return;
  if (eglMakeCurrent(Display(), EGL_NO_SURFACE, EGL_NO_SURFACE, g.context)) {
    for (auto& [mesh, b] : g.meshes) {
      glDeleteBuffers(1, &b.vbo);
      glDeleteBuffers(1, &b.ebo);
      glDeleteVertexArrays(1, &b.vao);
    }
    glDeleteProgram(g.program);
    glDeleteRenderbuffers(1, &g.color);
    glDeleteRenderbuffers(1, &g.depth);
    glDeleteFramebuffers(1, &g.fbo);
    if (g.resolve_fbo) {
      glDeleteRenderbuffers(1, &g.resolve_color);
      glDeleteRenderbuffers(1, &g.resolve_depth);
      glDeleteFramebuffers(1, &g.resolve_fbo);
    }
  }
  eglMakeCurrent(Display(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(Display(), g.context);
}

void Renderer::Render(const std::vector<Visual>& visuals, const View& view,
                      const Eigen::Vector3f& background, cv::Mat& out) {
  Gpu& g = *gpu_;
  g.MakeCurrent();
  glBindFramebuffer(GL_FRAMEBUFFER, g.fbo);
  glViewport(0, 0, g.width, g.height);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glClearColor(background.x(), background.y(), background.z(), 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(g.program);
  const Eigen::Matrix4f view_projection = view.ProjectionMatrix() * view.ViewMatrix();
  const Eigen::Vector3f light = Eigen::Vector3f(-0.4f, 0.3f, -1.0f).normalized();
  glUniform3fv(g.u_light, 1, light.data());
  const Eigen::Vector3f eye = view.eye.cast<float>();
  glUniform3fv(g.u_eye, 1, eye.data());

  for (const Visual& v : visuals) {
    std::shared_ptr<const Mesh> mesh;
    Eigen::Vector3f scale = Eigen::Vector3f::Ones();
    switch (v.shape->kind) {
      case Shape::Kind::kBox: mesh = UnitCube(); scale = v.shape->size.cast<float>(); break;
      case Shape::Kind::kSphere: mesh = UnitSphere(); scale = v.shape->size.cast<float>(); break;
      case Shape::Kind::kCylinder: mesh = UnitCylinder(); scale = v.shape->size.cast<float>(); break;
      case Shape::Kind::kMesh: mesh = v.shape->mesh; break;
    }
    const Gpu::Buffers& b = g.Upload(mesh);
    Eigen::Matrix4f model = v.pose.matrix().cast<float>();
    model.block<3, 3>(0, 0) *= scale.asDiagonal();
    const Eigen::Matrix4f mvp = view_projection * model;
    const Eigen::Matrix3f normal = model.block<3, 3>(0, 0).inverse().transpose();
    glUniformMatrix4fv(g.u_mvp, 1, GL_FALSE, mvp.data());
    glUniformMatrix4fv(g.u_model, 1, GL_FALSE, model.data());
    glUniformMatrix3fv(g.u_normal, 1, GL_FALSE, normal.data());
    glUniform4fv(g.u_color, 1, v.rgba.data());
    glBindVertexArray(b.vao);
    glDrawElements(GL_TRIANGLES, b.count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
  GLuint read_fbo = g.fbo;
  if (g.samples > 0) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, g.fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, g.resolve_fbo);
    glBlitFramebuffer(0, 0, g.width, g.height, 0, 0, g.width, g.height,
                      GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT, GL_NEAREST);
    read_fbo = g.resolve_fbo;
  }
  glBindFramebuffer(GL_FRAMEBUFFER, read_fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, g.width, g.height, GL_RGBA, GL_UNSIGNED_BYTE, g.rgba.data);
  // OpenGL's rows start at the bottom.
  cv::flip(g.rgba, g.rgba, 0);
  cv::cvtColor(g.rgba, out, cv::COLOR_RGBA2BGR);
}

double Renderer::DepthAt(const ImagePoint& p, const View& view) {
  Gpu& g = *gpu_;
  g.MakeCurrent();
  glBindFramebuffer(GL_FRAMEBUFFER, g.samples > 0 ? g.resolve_fbo : g.fbo);
  const int x = std::clamp(int(p.u * g.width), 0, g.width - 1);
  const int y = std::clamp(int(p.v * g.height), 0, g.height - 1);
  float z = 1.0f;
  glReadPixels(x, g.height - 1 - y, 1, 1, GL_DEPTH_COMPONENT, GL_FLOAT, &z);
  if (z >= 1.0f) return INFINITY;
  // Window depth back to distance along the axis (perspective projection, see ProjectionMatrix).
  const double n = view.near_m, f = view.far_m, ndc = 2.0 * z - 1.0;
  return 2.0 * n * f / (f + n - ndc * (f - n));
}

}  // namespace mimic::sim
