#include <cubist/core/atomic_file.h>
#include <cubist/core/cleanup.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/text.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <system_error>
#include <unistd.h>

namespace fs = std::filesystem;

namespace cubist {
namespace {
std::atomic<unsigned> gCounter{0};

/// The first output into a folder in this process removes what killed runs left there.
void sweepOnce(const fs::path& dir)
{
    static std::mutex m;
    static std::set<std::string> swept;
    std::error_code ec;
    const std::string key = fs::weakly_canonical(fs::absolute(dir, ec), ec).string();
    {
        std::lock_guard<std::mutex> lock(m);
        if (!swept.insert(key).second) return;
    }
    removeStaleTemporaries(dir.string());
}

std::string tempSibling(const fs::path& target)
{
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    const std::string name = "." + target.stem().string() + ".cubist-tmp-" +
                             std::to_string(::getpid()) + "-" + std::to_string(gCounter++) +
                             target.extension().string();
    return (dir / name).string();
}
} // namespace

AtomicFile::AtomicFile(std::string target) : mTarget(std::move(target))
{
    if (mTarget.empty()) throw ValueError("output path is empty");
    const fs::path t(mTarget);
    if (fs::is_directory(t)) throw IoError(mTarget + ": output path is a folder, expected a file");
    // Create missing parents, remembering which, so that an uncommitted output leaves none.
    fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
    std::vector<fs::path> missing;
    for (fs::path p = dir; !p.empty() && !fs::exists(p); p = p.parent_path()) {
        missing.push_back(p);
        if (p == p.parent_path()) break;
    }
    for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
        std::error_code ec;
        // made and registered at once (a signal's cleanup finds it registered, or it is never made)
        const bool made = createTemporaryFolder(it->string(), ec);
        if (!made && ec) {
            for (auto& d : mCreatedDirs) {
                fs::remove(d, ec);
                unregisterTemporary(d);
            }
            throw IoError(mTarget + ": cannot create folder " + it->string() + " (" +
                          ec.message() + ")");
        }
        if (!made) continue; // made meanwhile by another writer: not ours to remove
        mCreatedDirs.insert(mCreatedDirs.begin(), it->string());
    }
    if (!fs::is_directory(dir))
        throw IoError(mTarget + ": " + dir.string() + " is not a folder");
    if (::access(dir.c_str(), W_OK) != 0)
        throw IoError(mTarget + ": folder " + dir.string() + " is not writable");
    sweepOnce(dir);
    mTemp = tempSibling(t);
    registerTemporary(mTemp);
}

AtomicFile::AtomicFile(AtomicFile&& o) noexcept
    : mTarget(std::move(o.mTarget)), mTemp(std::move(o.mTemp)),
      mCreatedDirs(std::move(o.mCreatedDirs)), mCommitted(o.mCommitted)
{
    o.mCommitted = true; // the moved-from object owns nothing
    o.mCreatedDirs.clear();
}

AtomicFile::~AtomicFile()
{
    if (mCommitted) return;
    std::error_code ec;
    if (!mTemp.empty()) {
        fs::remove(mTemp, ec);
        unregisterTemporary(mTemp);
    }
    for (auto& d : mCreatedDirs) {
        fs::remove(d, ec); // removes only empty folders
        unregisterTemporary(d);
    }
}

void AtomicFile::writeBytes(const void* data, std::size_t size)
{
    // Plain system calls, so that the reason of a failure (ENOSPC, EDQUOT, EIO) is the one
    // reported, and the temporary's hidden name never reaches the message.
    const int fd = ::open(mTemp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) throw IoError(mTarget + ": cannot write (" + std::strerror(errno) + ")");
    const char* p = static_cast<const char*>(data);
    std::size_t left = size;
    int err = 0;
    while (left > 0 && !err) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) err = n < 0 ? errno : ENOSPC;
        else {
            p += n;
            left -= std::size_t(n);
        }
    }
    if (::close(fd) != 0 && !err) err = errno;
    if (err) throw IoError(mTarget + ": cannot write (" + std::strerror(err) + ")");
}

void AtomicFile::commit()
{
    if (mCommitted) return;
    std::error_code ec;
    if (!fs::exists(mTemp)) throw IoError(mTarget + ": writer produced no file");
    fs::rename(mTemp, mTarget, ec);
    if (ec) throw IoError(mTarget + ": cannot rename temporary file into place (" +
                          ec.message() + ")");
    mCommitted = true;
    unregisterTemporary(mTemp);
    for (auto& d : mCreatedDirs) unregisterTemporary(d);
}

AtomicFileSet::~AtomicFileSet()
{
    while (!mFiles.empty()) mFiles.pop_back();
}

AtomicFile& AtomicFileSet::add(std::string target)
{
    mFiles.emplace_back(std::move(target));
    return mFiles.back();
}

void AtomicFileSet::commit()
{
    for (auto& f : mFiles)
        if (!std::filesystem::exists(f.tempPath()))
            throw IoError(f.target() + ": writer produced no file");
    for (auto& f : mFiles) f.commit();
}

void ensureNotAnInput(const std::string& output, const std::vector<std::string>& inputs)
{
    InputSet set;
    set.add(inputs);
    set.check(output);
}

} // namespace cubist
