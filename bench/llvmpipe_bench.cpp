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
#include "machine_state.h"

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

/// Column-major GL matrix of a perspective view (the light's, or the camera's), with
/// GL's eye space (-z forward) and a finite far plane enclosing the scene.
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

GLuint link(const char* vs, const char* fs) {
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, compile(GL_VERTEX_SHADER, vs));
  glAttachShader(prog, compile(GL_FRAGMENT_SHADER, fs));
  glLinkProgram(prog);
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  return ok ? prog : 0;
}

/// The depth-only program of both benchmarks' light pass: positions through `m`, no
/// fragment output.
GLuint depthProgram() {
  return link("#version 330 core\nlayout(location=0) in vec3 p;\nuniform mat4 m;\n"
              "void main(){gl_Position=m*vec4(p,1.0);}\n",
              "#version 330 core\nvoid main(){}\n");
}

/// The scene's world-space triangles in GL buffers (attribute 0: position), bound.
struct Geometry {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei indices = 0;
  explicit Geometry(const penumbra::WorldGeometry& world) {
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(1, &vbo);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(world.wsPositions.size() * sizeof(glm::vec3)),
                 world.wsPositions.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(world.triangles.size() * sizeof(glm::uvec3)),
                 world.triangles.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
    indices = static_cast<GLsizei>(world.triangles.size() * 3);
  }
  ~Geometry() {
    glDeleteBuffers(1, &vbo);
    glDeleteBuffers(1, &ibo);
    glDeleteVertexArrays(1, &vao);
  }
  Geometry(const Geometry&) = delete;
  Geometry& operator=(const Geometry&) = delete;
};

/// A size x size 32-bit float depth texture attached to a new framebuffer with no
/// colour buffer; `fbo` is 0 if the framebuffer is incomplete.
struct DepthTarget {
  GLuint tex = 0, fbo = 0;
  explicit DepthTarget(int size) {
    glGenTextures(1, &tex);
    glBindTexture(GL_TEXTURE_2D, tex);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, size, size, 0, GL_DEPTH_COMPONENT, GL_FLOAT, nullptr);
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, tex, 0);
    glDrawBuffer(GL_NONE);
    glReadBuffer(GL_NONE);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      glDeleteFramebuffers(1, &fbo);
      fbo = 0;
    }
  }
  ~DepthTarget() {
    if (fbo) glDeleteFramebuffers(1, &fbo);
    glDeleteTextures(1, &tex);
  }
  DepthTarget(const DepthTarget&) = delete;
  DepthTarget& operator=(const DepthTarget&) = delete;
};

void BM_LlvmpipeLightDepth(benchmark::State& state) {
  GlContext& c = gl();
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto& s = benchScene(static_cast<int>(state.range(0)));
  const int size = s.light.width;

  const Geometry geometry(s.world);
  const DepthTarget target(size);
  if (!target.fbo) {
    state.SkipWithError("incomplete framebuffer");
    return;
  }
  const GLuint prog = depthProgram();
  if (!prog) {
    state.SkipWithError("shader program does not link");
    return;
  }
  glUseProgram(prog);
  const double farPlane = 4.0 * s.world.diameter() + glm::length(s.light.wsEye);
  glUniformMatrix4fv(glGetUniformLocation(prog, "m"), 1, GL_FALSE, lightMatrix(s.light, farPlane).data());
  glViewport(0, 0, size, size);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  auto pass = [&] {
    glClear(GL_DEPTH_BUFFER_BIT);
    glDrawElements(GL_TRIANGLES, geometry.indices, GL_UNSIGNED_INT, nullptr);
    glFinish();
  };
  pass();  // warm-up: shader compilation and first-touch allocation
  for (auto _ : state) pass();

  // Sanity check that llvmpipe drew what we drew: the covered fraction of the map.
  std::vector<float> depth(static_cast<std::size_t>(size) * size);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, target.fbo);
  glReadPixels(0, 0, size, size, GL_DEPTH_COMPONENT, GL_FLOAT, depth.data());
  std::size_t covered = 0;
  for (float d : depth) covered += d < 1.0f;
  state.counters["covered"] = static_cast<double>(covered) / depth.size();
  state.counters["tris/s"] =
      benchmark::Counter(static_cast<double>(s.world.triangles.size()), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["c2c_ns"] = penumbra::bench::lineTransferNs();  // the machine state (machine_state.h)
  state.SetLabel(s.label + " 2048^2 " + c.renderer);
  glDeleteProgram(prog);
}

BENCHMARK(BM_LlvmpipeLightDepth)->ArgName("scene")->DenseRange(0, penumbra::bench::kNumCases - 1)->UseRealTime()->Unit(benchmark::kMillisecond);

/// A whole PCF frame, for issue 13's "a PCSS frame is faster than llvmpipe's PCF 5x5
/// frame": the same 2048^2 depth pass as BM_LlvmpipeLightDepth, then the camera pass
/// at the scene's 1280 x 720 with a fragment shader that takes 5 x 5 taps of the map
/// through a sampler2DShadow with linear filtering (each tap a bilinear 2 x 2 compare,
/// as Penumbra's `pcf` taps are) and shades Lambert from the light with the face
/// normal (from derivatives), into an RGBA8 target; glFinish ends the iteration.
/// Counter `shadowed`: the fraction of covered pixels with visibility below 0.5, a
/// sanity check that the map was sampled where the shadows are.
void BM_LlvmpipePcfFrame(benchmark::State& state) {
  GlContext& c = gl();
  if (!c.error.empty()) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  const auto& s = benchScene(static_cast<int>(state.range(0)));
  const int size = s.light.width, cw = s.camera.width, ch = s.camera.height;

  const Geometry geometry(s.world);
  const DepthTarget light(size);
  const GLuint tex = light.tex, lightFbo = light.fbo;
  glBindTexture(GL_TEXTURE_2D, tex);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  const bool lightOk = lightFbo != 0;
  GLuint camFbo, rb[2];
  glGenFramebuffers(1, &camFbo);
  glBindFramebuffer(GL_FRAMEBUFFER, camFbo);
  glGenRenderbuffers(2, rb);
  glBindRenderbuffer(GL_RENDERBUFFER, rb[0]);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, cw, ch);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
  glBindRenderbuffer(GL_RENDERBUFFER, rb[1]);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, cw, ch);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
  if (!lightOk || glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    state.SkipWithError("incomplete framebuffer");
    return;
  }
  const GLuint depthProg = depthProgram();
  const GLuint pcfProg = link(
      "#version 330 core\nlayout(location=0) in vec3 p;\nuniform mat4 m;\nout vec3 wsPos;\n"
      "void main(){wsPos=p;gl_Position=m*vec4(p,1.0);}\n",
      "#version 330 core\nin vec3 wsPos;\nuniform mat4 lightM;\nuniform sampler2DShadow map;\n"
      "uniform vec3 lightPos;\nuniform float texel;\nuniform float bias;\nout vec4 color;\n"
      "void main(){\n"
      "  vec3 n=normalize(cross(dFdx(wsPos),dFdy(wsPos)));\n"
      "  vec4 lc=lightM*vec4(wsPos,1.0);\n"
      "  vec3 q=lc.xyz/lc.w*0.5+0.5;\n"
      "  float v=0.0;\n"
      "  for(int j=-2;j<=2;++j) for(int i=-2;i<=2;++i) v+=texture(map,vec3(q.xy+vec2(i,j)*texel,q.z-bias));\n"
      "  v/=25.0;\n"
      "  float ndl=abs(dot(n,normalize(lightPos-wsPos)));\n"
      "  color=vec4(vec3(0.08+0.92*ndl*v),v);\n"
      "}\n");
  if (!depthProg || !pcfProg) {
    state.SkipWithError("shader program does not link");
    return;
  }
  const double lightFar = 4.0 * s.world.diameter() + glm::length(s.light.wsEye);
  const double camFar = 4.0 * s.world.diameter() + glm::length(s.camera.wsEye);
  const std::vector<float> lightM = lightMatrix(s.light, lightFar), camM = lightMatrix(s.camera, camFar);
  glUseProgram(depthProg);
  glUniformMatrix4fv(glGetUniformLocation(depthProg, "m"), 1, GL_FALSE, lightM.data());
  glUseProgram(pcfProg);
  glUniformMatrix4fv(glGetUniformLocation(pcfProg, "m"), 1, GL_FALSE, camM.data());
  glUniformMatrix4fv(glGetUniformLocation(pcfProg, "lightM"), 1, GL_FALSE, lightM.data());
  glUniform1i(glGetUniformLocation(pcfProg, "map"), 0);
  glUniform3f(glGetUniformLocation(pcfProg, "lightPos"), static_cast<float>(s.light.wsEye.x),
              static_cast<float>(s.light.wsEye.y), static_cast<float>(s.light.wsEye.z));
  glUniform1f(glGetUniformLocation(pcfProg, "texel"), 1.0f / static_cast<float>(size));
  // A constant window-space depth bias: 5e-6 gives 4.8% of the covered pixels V < 0.5,
  // against 5.0% for Penumbra's pcf 5x5 (2e-4 under-shadowed, 2.4%; 0 is acne, 50%).
  glUniform1f(glGetUniformLocation(pcfProg, "bias"), 5e-6f);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  const GLsizei count = geometry.indices;
  auto frame = [&] {
    glBindFramebuffer(GL_FRAMEBUFFER, lightFbo);
    glViewport(0, 0, size, size);
    glUseProgram(depthProg);
    glBindTexture(GL_TEXTURE_2D, 0);
    glClear(GL_DEPTH_BUFFER_BIT);
    glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, nullptr);
    glBindFramebuffer(GL_FRAMEBUFFER, camFbo);
    glViewport(0, 0, cw, ch);
    glUseProgram(pcfProg);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, tex);
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, nullptr);
    glFinish();
  };
  frame();  // warm-up: shader compilation and first-touch allocation
  for (auto _ : state) frame();

  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(cw) * ch * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, camFbo);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, cw, ch, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  std::size_t covered = 0, shadowed = 0;
  for (std::size_t i = 0; i < rgba.size(); i += 4) {
    if (rgba[i] == 0) continue;  // cleared: no surface (every surface is at least 0.08)
    ++covered;
    shadowed += rgba[i + 3] < 128;
  }
  state.counters["covered"] = static_cast<double>(covered) / (static_cast<double>(cw) * ch);
  state.counters["shadowed"] = covered ? static_cast<double>(shadowed) / static_cast<double>(covered) : 0.0;
  state.counters["c2c_ns"] = penumbra::bench::lineTransferNs();
  state.SetLabel(s.label + " PCF 5x5 frame " + std::to_string(cw) + "x" + std::to_string(ch) + ", 2048^2 " + c.renderer);
  glDeleteFramebuffers(1, &camFbo);
  glDeleteRenderbuffers(2, rb);
  glDeleteProgram(depthProg);
  glDeleteProgram(pcfProg);
}

BENCHMARK(BM_LlvmpipePcfFrame)->ArgName("scene")->Arg(0)->UseRealTime()->Unit(benchmark::kMillisecond);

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
