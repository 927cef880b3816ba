#pragma once
// Shared helpers for the tests: temporary folders, paths into the source tree, running the CLI.
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace cubist::test {

/// A fresh folder under the system temp dir, removed with everything in it on destruction.
class TempDir {
public:
    TempDir();
    ~TempDir();
    const std::string& path() const { return mPath; }
    std::string operator/(const std::string& name) const { return mPath + "/" + name; }

private:
    std::string mPath;
};

/// A path inside the source tree (e.g. "data-samples/moving_square").
std::string sourcePath(const std::string& rel);

struct RunResult {
    int status = -1; ///< exit status
    std::string out, err;
};
/// Runs the built `cubist` with arguments (shell-quoted here) and captures its output.
RunResult runCubist(const std::vector<std::string>& args);

/// The same with a hang guard: killed after `seconds` (status 124 then). Not a speed test: the
/// guard only turns a runaway (a FIFO that blocks, a size that allocates for minutes) into a
/// failure instead of a stuck suite.
RunResult runCubistFor(int seconds, const std::vector<std::string>& args);

/// The bad-input contract, strictly: exit status 1, stderr exactly one line that starts with
/// "cubist: error: " (nothing before it, no control characters in it) and contains every
/// string of `mentions`. Returns the line. Use inside EXPECT/ASSERT-free code: records
/// GoogleTest failures itself.
std::string expectErrorLine(const RunResult& r, const std::vector<std::string>& mentions);

/// Appends `v`'s bytes as this (little-endian) machine holds them: for building binary files
/// such as .cbs records byte by byte.
template <typename T>
void put(std::string& out, T v)
{
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
}

/// A whole file's bytes ("" if it cannot be read), and a file written with exactly `bytes`.
std::string slurp(const std::string& path);
void spit(const std::string& path, const std::string& bytes);

/// Files (recursively) under a folder, sorted; empty if the folder is missing.
std::vector<std::string> listFiles(const std::string& dir);

/// One channel of an EXR file as float (half channels converted), row 0 at the top; `width`
/// and `height` receive its data window's size. Throws what OpenEXR throws for a bad file.
std::vector<float> readExrChannel(const std::string& path, const std::string& channel, int& width, int& height);

/// Writes a synthetic 8-bit RGB PNG sequence frame_0000.png.. of w x h x n with known content
/// (a gradient plus a moving square); returns the printf pattern.
std::string writePngSequence(const std::string& dir, int w, int h, int n, int depthBits = 8);

/// A version 3 solids file's bytes in format version 2 (what cubist wrote before the block
/// index): the block count and the index taken out, the checksum over the whole payload again.
/// For tests of the readers of older files.
std::string solidsAsVersion2(const std::string& v3);

/// What f throws as a cubist::Error, or "(no error)" when it returns.
std::string errorOf(const std::function<void()>& f);

} // namespace cubist::test
