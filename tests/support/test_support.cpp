#include "test_support.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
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

static std::string slurp(const std::string& path)
{
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

RunResult runCubist(const std::vector<std::string>& args)
{
    TempDir d;
    std::string cmd = quote(CUBIST_EXE);
    for (const auto& a : args) cmd += " " + quote(a);
    cmd += " >" + quote(d / "out") + " 2>" + quote(d / "err") + " </dev/null";
    const int raw = std::system(cmd.c_str());
    RunResult r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
    r.out = slurp(d / "out");
    r.err = slurp(d / "err");
    return r;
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

} // namespace cubist::test
