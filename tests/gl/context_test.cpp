// The OpenGL context's failure path: a context that cannot be made is one ValueError naming
// the platform and the call that failed, never a crash; and `cubist render --backend gl`
// against `--backend cpu`.
#include "gl_support.h"
#include "test_support.h"

#include <cubist/core/error.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <optional>

using namespace cubist;
namespace fs = std::filesystem;

namespace {

/// Sets an environment variable for the scope (restoring what was there).
class ScopedEnv {
public:
    ScopedEnv(const char* name, const char* value) : mName(name)
    {
        if (const char* v = std::getenv(name)) mOld = v;
        if (value) setenv(name, value, 1);
        else unsetenv(name);
    }
    ~ScopedEnv()
    {
        if (mOld) setenv(mName.c_str(), mOld->c_str(), 1);
        else unsetenv(mName.c_str());
    }

private:
    std::string mName;
    std::optional<std::string> mOld;
};

std::string errorOf(const gl::ContextOptions& o)
{
    try {
        gl::Renderer r(o);
        return "";
    } catch (const ValueError& e) {
        return e.what();
    }
}

void expectOneLine(const std::string& e, const std::vector<std::string>& mentions)
{
    EXPECT_FALSE(e.empty());
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    for (const auto& m : mentions) EXPECT_NE(e.find(m), std::string::npos) << "'" << m << "' not in: " << e;
}

} // namespace

TEST(GlContextFailure, AMissingDeviceIsNamed)
{
    const std::string e = errorOf({"device:99"});
    expectOneLine(e, {"OpenGL context could not be created", "platform device:99", "device"});
    std::cout << "[ error ] " << e << "\n";
}

TEST(GlContextFailure, TheEnvironmentVariableChoosesAndIsNamed)
{
    ScopedEnv env("CUBIST_GL_PLATFORM", "device:4096");
    const std::string e = errorOf({});
    expectOneLine(e, {"CUBIST_GL_PLATFORM=device:4096"});
    // an explicit platform wins over the variable
    EXPECT_EQ(errorOf({"surfaceless"}), "") << "surfaceless should work here (Mesa)";
}

TEST(GlContextFailure, UnknownPlatformsAndGlxWithoutADisplay)
{
    expectOneLine(errorOf({"vulkan"}), {"platform vulkan", "expected auto, surfaceless, device, device:N, default or glx"});
    expectOneLine(errorOf({"device:x"}), {"device:x", "expected device:N"});
    ScopedEnv display("DISPLAY", nullptr);
    expectOneLine(errorOf({"glx"}), {"glx:", "DISPLAY"});
}

TEST(GlContextFailure, RenderersSideBySideEachDrawTheirOwn)
{
    gl::Renderer a, b;
    draw::DrawList d;
    d.width = 8;
    d.height = 4;
    d.background = {1, 0, 0};
    const Image ia = a.draw(d);
    d.background = {0, 1, 0};
    d.width = 5;
    const Image ib = b.draw(d);
    d.background = {0, 0, 1};
    const Image ia2 = a.draw(d);
    EXPECT_EQ(ia.data[0], 1.0f);
    EXPECT_EQ(ib.data[1], 1.0f);
    EXPECT_EQ(ib.width, 5);
    EXPECT_EQ(ia2.data[2], 1.0f);
    EXPECT_NE(a.colourTexture(), 0u);
}

TEST(GlRenderCli, BackendGlWritesTheCpuFramesAndBadContextsAreOneLine)
{
    test::TempDir d;
    const std::string square = test::sourcePath("data-samples/moving_square");
    for (const char* style : {"mosaic", "tiles"}) {
        const std::string cpu = d / (std::string(style) + "_cpu"), glOut = d / (std::string(style) + "_gl");
        auto r = test::runCubist({"render", square, "--style", style, "--frames", "2:4", "--float", "--layers", "id", "-o", cpu});
        ASSERT_EQ(r.status, 0) << r.err;
        r = test::runCubist({"render", square, "--style", style, "--frames", "2:4", "--float", "--layers", "id",
                             "--backend", "gl", "-o", glOut});
        ASSERT_EQ(r.status, 0) << r.err;
        const auto a = test::listFiles(cpu), b = test::listFiles(glOut);
        ASSERT_EQ(a.size(), 3u);
        ASSERT_EQ(b.size(), 3u);
        for (std::size_t k = 0; k < a.size(); ++k)
            for (const char* c : {"R", "G", "B", "A", "id"}) {
                int w1, h1, w2, h2;
                const auto x = test::readExrChannel(a[k], c, w1, h1), y = test::readExrChannel(b[k], c, w2, h2);
                ASSERT_EQ(w1, w2);
                ASSERT_EQ(h1, h2);
                std::size_t far = 0;
                for (std::size_t i = 0; i < x.size(); ++i) far += std::abs(x[i] - y[i]) > 1e-6f;
                EXPECT_EQ(far, 0u) << style << " frame " << k << " channel " << c;
            }
    }
    // A context that cannot be made: one line, nothing written; the CPU back end still works.
    ScopedEnv env("CUBIST_GL_PLATFORM", "device:99");
    auto r = test::runCubist({"render", square, "--style", "mosaic", "--frames", "0:1", "--backend", "gl", "-o", d / "bad"});
    test::expectErrorLine(r, {"--backend gl: OpenGL context could not be created", "CUBIST_GL_PLATFORM=device:99",
                              "--backend cpu"});
    EXPECT_FALSE(fs::exists(d / "bad"));
    r = test::runCubist({"render", square, "--style", "mosaic", "--frames", "0:1", "--backend", "cpu", "-o", d / "cpu"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::listFiles(d / "cpu").size(), 2u);
    r = test::runCubist({"render", square, "--style", "mosaic", "--backend", "vulkan", "-o", d / "v"});
    test::expectErrorLine(r, {"--backend vulkan", "expected cpu or gl"});
}
