#pragma once
// Writes whose failures are told in the system's words ("No space left on device"), for the
// writers of this module.
#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <string>
#include <sys/statvfs.h>
#include <unistd.h>

namespace cubist::output::detail {

/// Writes `bytes` to `file`; IoError "TARGET: cannot write (the system's reason)".
inline void writeChecked(const std::string& file, const std::string& target, const void* data, std::size_t size)
{
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    int err = fd < 0 ? errno : 0;
    for (std::size_t done = 0; err == 0 && done < size;) {
        const ssize_t k = ::write(fd, static_cast<const char*>(data) + done, size - done);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) err = k < 0 ? errno : EIO;
        else done += std::size_t(k);
    }
    if (fd >= 0 && ::close(fd) != 0 && err == 0) err = errno;
    if (err != 0) throw IoError(printable(target) + ": cannot write (" + std::strerror(err) + ")");
}

/// Why a written file did not read back: a full disk when next to nothing is left free.
inline std::string writeFailure(const std::string& file, const std::string& otherwise)
{
    struct statvfs s {};
    const std::string dir = std::filesystem::path(file).parent_path().string();
    if (::statvfs(dir.empty() ? "." : dir.c_str(), &s) == 0 &&
        double(s.f_bavail) * double(s.f_frsize) < 256.0 * 1024)
        return std::strerror(ENOSPC);
    return otherwise;
}

} // namespace cubist::output::detail
