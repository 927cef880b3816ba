#include "test_support.h"

#include <cubist/core/error.h>
#include <cubist/core/hash.h>

#include <gtest/gtest.h>

#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace cubist::test {

TempDir::TempDir()
{
    std::string tmpl = (fs::temp_directory_path() / "cubist-test-XXXXXX").string();
    char* p = ::mkdtemp(tmpl.data());
    if (!p) throw std::runtime_error("mkdtemp failed");
    mPath = p;
}

TempDir::~TempDir()
{
    std::error_code ec;
    fs::remove_all(mPath, ec);
}

std::string sourcePath(const std::string& rel) { return std::string(CUBIST_SOURCE_DIR) + "/" + rel; }

static std::string quote(const std::string& s)
{
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

std::string slurp(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

void spit(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

RunResult runCubist(const std::vector<std::string>& args) { return runCubistFor(0, args); }

RunResult runCubistFor(int seconds, const std::vector<std::string>& args)
{
    TempDir d;
    std::string cmd = seconds > 0 ? "timeout -s KILL " + std::to_string(seconds) + " " + quote(CUBIST_EXE)
                                  : quote(CUBIST_EXE);
    for (const auto& a : args) cmd += " " + quote(a);
    cmd += " >" + quote(d / "out") + " 2>" + quote(d / "err") + " </dev/null";
    const int raw = std::system(cmd.c_str());
    RunResult r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
    if (seconds > 0 && r.status == 137) r.status = 124; // timeout's KILL
    r.out = slurp(d / "out");
    r.err = slurp(d / "err");
    return r;
}

std::string expectErrorLine(const RunResult& r, const std::vector<std::string>& mentions)
{
    EXPECT_EQ(r.status, 1) << r.err;
    const std::string prefix = "cubist: error: ";
    EXPECT_EQ(r.err.compare(0, prefix.size(), prefix), 0) << "stderr does not start with the error line:\n" << r.err;
    const auto nl = r.err.find('\n');
    EXPECT_EQ(nl, r.err.size() - 1) << "stderr is not exactly one line:\n" << r.err;
    const std::string line = r.err.substr(0, nl);
    for (unsigned char c : line) EXPECT_FALSE(c < 0x20 || c == 0x7f) << "control character in: " << line;
    for (const auto& m : mentions) EXPECT_NE(line.find(m), std::string::npos) << "'" << m << "' not in: " << line;
    return line;
}

std::vector<std::string> listFiles(const std::string& dir)
{
    std::vector<std::string> out;
    std::error_code ec;
    if (!fs::exists(dir, ec)) return out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file()) out.push_back(e.path().string());
    std::sort(out.begin(), out.end());
    return out;
}

std::string writePngSequence(const std::string& dir, int w, int h, int n, int depthBits)
{
    fs::create_directories(dir);
    const double maxCode = depthBits == 16 ? 65535.0 : 255.0;
    for (int k = 0; k < n; ++k) {
        cv::Mat m(h, w, depthBits == 16 ? CV_16UC3 : CV_8UC3);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const bool sq = x >= 2 + 2 * k && x < 10 + 2 * k && y >= 3 + k && y < 11 + k;
                const double v[3] = {double(x) / (w - 1), double(y) / (h - 1),
                                     sq ? 1.0 : double((x * 7 + y * 13 + k * 5) % 17) / 16.0};
                for (int c = 0; c < 3; ++c) {
                    const auto code = std::lround(v[2 - c] * maxCode); // BGR
                    if (depthBits == 16) m.at<cv::Vec3w>(y, x)[c] = std::uint16_t(code);
                    else m.at<cv::Vec3b>(y, x)[c] = std::uint8_t(code);
                }
            }
        char name[64];
        std::snprintf(name, sizeof name, "/frame_%04d.png", k);
        cv::imwrite(dir + name, m);
    }
    return dir + "/frame_%04d.png";
}

std::vector<float> readExrChannel(const std::string& path, const std::string& channel, int& width, int& height)
{
    Imf::InputFile in(path.c_str());
    const auto dw = in.header().dataWindow();
    width = dw.max.x - dw.min.x + 1;
    height = dw.max.y - dw.min.y + 1;
    std::vector<float> px(std::size_t(width) * height);
    Imf::FrameBuffer fb;
    // The slice's base points at pixel (0, 0) of the data window's coordinates.
    char* base = reinterpret_cast<char*>(px.data()) - (std::ptrdiff_t(dw.min.x) + std::ptrdiff_t(dw.min.y) * width) * 4;
    fb.insert(channel.c_str(), Imf::Slice(Imf::FLOAT, base, 4, 4 * std::size_t(width)));
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
    return px;
}

std::string solidsAsVersion2(const std::string& v3)
{
    std::uint32_t metaLen = 0;
    std::uint64_t blocks = 0;
    if (v3.size() < 36) throw std::runtime_error("solidsAsVersion2: not a solids file");
    std::memcpy(&metaLen, v3.data() + 32, 4);
    const std::size_t headEnd = 32 + 4 + metaLen + 16;
    std::memcpy(&blocks, v3.data() + headEnd - 8, 8);
    std::string payload = v3.substr(32, headEnd - 8 - 32) + v3.substr(headEnd, v3.size() - headEnd - 36 * blocks);
    std::string f = "CBSOLIDS";
    put<std::uint32_t>(f, 2);
    put<std::uint32_t>(f, 0);
    put<std::uint64_t>(f, payload.size());
    put<std::uint64_t>(f, fnv1a64(payload));
    return f + payload;
}

std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

} // namespace cubist::test
