// Peer comparison: the same light depth pass in Mesa's llvmpipe, the CPU OpenGL
// driver, through EGL surfaceless (no X server).
//
//   ./build/bench/bench_llvmpipe --lp-threads=2 --benchmark_repetitions=5
//
// Each iteration clears a 2048^2 GL_DEPTH_COMPONENT32F attachment, draws the
// scene's triangles from the light with a depth-only program, and waits with
// glFinish, so the time is the whole pass, as in bench_raster's BM_LightDepth.
// Geometry and view come from bench_scenes.h: the same triangles, the same light.
//
// llvmpipe's thread count is LP_NUM_THREADS, read when the driver loads, so it is
// a command-line flag here (--lp-threads=N, default 2). glibc's heap trimming is
// disabled by re-executing with GLIBC_TUNABLES=glibc.malloc.trim_threshold=
// 4294967295 unless --stock-malloc is given (see bench/README.md for why).
#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_scenes.h"

namespace {

using penumbra::bench::benchScene;

struct GlContext {
  EGLDisplay dpy = EGL_NO_DISPLAY;
  EGLContext ctx = EGL_NO_CONTEXT;
  std::string error;
  std::string renderer;

  GlContext() {
    auto getPlatformDisplay =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!getPlatformDisplay) {
      error = "eglGetPlatformDisplayEXT unavailable";
      return;
    }
    dpy = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, nullptr, nullptr)) {
      error = "cannot initialise the surfaceless EGL display";
      return;
    }
    eglBindAPI(EGL_OPENGL_API);
    const EGLint cfgAttr[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0, EGL_NONE};
    EGLConfig cfg;
    EGLint n = 0;
    if (!eglChooseConfig(dpy, cfgAttr, &cfg, 1, &n) || n < 1) {
      error = "no EGL config";
      return;
    }
    const EGLint ctxAttr[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctxAttr);
    if (ctx == EGL_NO_CONTEXT || !eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
      error = "cannot create a GL 3.3 core context";
      return;
    }
    renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  }
};

GlContext& gl() {
  static GlContext c;
  return c;
}

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  return s;
}

/// Column-major GL matrix: our light view, with GL's eye space (-z forward) and a
/// finite far plane enclosing the scene.
std::vector<float> lightMatrix(const penumbra::RasterView& v, double farPlane) {
  const double n = v.nearPlane, f = farPlane;
  const glm::dvec3 r = v.basis.right, u = v.basis.up, b = -v.basis.forward, e = v.wsEye;
  const glm::dmat4 view(r.x, u.x, b.x, 0, r.y, u.y, b.y, 0, r.z, u.z, b.z, 0, -glm::dot(r, e), -glm::dot(u, e),
                        -glm::dot(b, e), 1);
  glm::dmat4 proj(0.0);
  proj[0][0] = 1.0 / v.tanHalfX;
  proj[1][1] = 1.0 / v.tanHalfY;
  proj[2][2] = -(f + n) / (f - n);
  proj[2][3] = -1.0;
  proj[3][2] = -2.0 * f * n / (f - n);
  const glm::dmat4 m = proj * view;
  std::vector<float> out(16);
  for (int c = 0; c < 4; ++c)
    for (int k = 0; k < 4; ++k) out[c * 4 + k] = static_cast<float>(m[c][k]);
  return out;
}

void BM_LlvmpipeLightDepth(benchmark::State& state) {
  GlContext& c = gl();
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto& s = benchScene(static_cast<int>(state.range(0)));
  const int size = s.light.width;

  GLuint vao, vbo, ibo, tex, fbo;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  glGenBuffers(1, &vbo);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(s.world.wsPositions.size() * sizeof(glm::vec3)),
               s.world.wsPositions.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(s.world.triangles.size() * sizeof(glm::uvec3)),
               s.world.triangles.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);

  glGenTextures(1, &tex);
  glBindTexture(GL_TEXTURE_2D, tex);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, size, size, 0, GL_DEPTH_COMPONENT, GL_FLOAT, nullptr);
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, tex, 0);
  glDrawBuffer(GL_NONE);
  glReadBuffer(GL_NONE);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    state.SkipWithError("incomplete framebuffer");
    return;
  }
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, compile(GL_VERTEX_SHADER, "#version 330 core\nlayout(location=0) in vec3 p;\n"
                                                  "uniform mat4 m;\nvoid main(){gl_Position=m*vec4(p,1.0);}\n"));
  glAttachShader(prog, compile(GL_FRAGMENT_SHADER, "#version 330 core\nvoid main(){}\n"));
  glLinkProgram(prog);
  glUseProgram(prog);
  const double farPlane = 4.0 * s.world.diameter() + glm::length(s.light.wsEye);
  glUniformMatrix4fv(glGetUniformLocation(prog, "m"), 1, GL_FALSE, lightMatrix(s.light, farPlane).data());
  glViewport(0, 0, size, size);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  const GLsizei count = static_cast<GLsizei>(s.world.triangles.size() * 3);
  auto pass = [&] {
    glClear(GL_DEPTH_BUFFER_BIT);
    glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, nullptr);
    glFinish();
  };
  pass();  // warm-up: shader compilation and first-touch allocation
  for (auto _ : state) pass();

  // Sanity check that llvmpipe drew what we drew: the covered fraction of the map.
  std::vector<float> depth(static_cast<std::size_t>(size) * size);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
  glReadPixels(0, 0, size, size, GL_DEPTH_COMPONENT, GL_FLOAT, depth.data());
  std::size_t covered = 0;
  for (float d : depth) covered += d < 1.0f;
  state.counters["covered"] = static_cast<double>(covered) / depth.size();
  state.counters["tris/s"] =
      benchmark::Counter(static_cast<double>(s.world.triangles.size()), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(s.label + " 2048^2 " + c.renderer);
  glDeleteFramebuffers(1, &fbo);
  glDeleteTextures(1, &tex);
  glDeleteBuffers(1, &vbo);
  glDeleteBuffers(1, &ibo);
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(prog);
}

BENCHMARK(BM_LlvmpipeLightDepth)->ArgName("scene")->DenseRange(0, penumbra::bench::kNumCases - 1)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  std::string threads = "2";
  bool stockMalloc = false;
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strncmp(argv[i], "--lp-threads=", 13) == 0) threads = argv[i] + 13;
    else if (std::strcmp(argv[i], "--stock-malloc") == 0) stockMalloc = true;
    else rest.push_back(argv[i]);
  }
  const char* tun = std::getenv("GLIBC_TUNABLES");
  if (!stockMalloc && (!tun || !std::strstr(tun, "trim_threshold"))) {
    setenv("GLIBC_TUNABLES", "glibc.malloc.trim_threshold=4294967295", 1);
    execv("/proc/self/exe", argv);  // glibc reads tunables only at start-up
  }
  setenv("LP_NUM_THREADS", threads.c_str(), 1);
  setenv("MESA_LOADER_DRIVER_OVERRIDE", "llvmpipe", 0);
  setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::AddCustomContext("lp_num_threads", threads);
  benchmark::AddCustomContext("glibc_tunables", std::getenv("GLIBC_TUNABLES") ? std::getenv("GLIBC_TUNABLES") : "");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
