#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/text.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace cubist {
namespace {

const char* kindOf(mode_t m)
{
    if (S_ISDIR(m)) return "a folder";
    if (S_ISFIFO(m)) return "a FIFO";
    if (S_ISCHR(m)) return "a character device";
    if (S_ISBLK(m)) return "a block device";
    if (S_ISSOCK(m)) return "a socket";
    return "not a regular file";
}

std::string noFile(const std::string& path, const std::string& what, int err)
{
    return printable(path) + ": cannot open " + what + " file (" + std::strerror(err) + ")";
}

} // namespace

void requireRegularFile(const std::string& path, const std::string& what)
{
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) throw IoError(noFile(path, what, errno));
    if (!S_ISREG(st.st_mode))
        throw IoError(printable(path) + ": " + kindOf(st.st_mode) + ", not a regular file (expected a " +
                      what + " file)");
}

std::string readInputFile(const std::string& path, std::size_t maxBytes, const std::string& what)
{
    // O_NONBLOCK: opening a FIFO for reading must not wait for a writer; fstat then refuses it.
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) throw IoError(noFile(path, what, errno));
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    struct stat st {};
    if (::fstat(fd, &st) != 0) throw IoError(noFile(path, what, errno));
    if (!S_ISREG(st.st_mode))
        throw IoError(printable(path) + ": " + kindOf(st.st_mode) + ", not a regular file (expected a " +
                      what + " file)");
    if (std::uint64_t(st.st_size) > maxBytes)
        throw IoError(printable(path) + ": " + std::to_string(st.st_size) + " bytes; a " + what +
                      " file may hold at most " + std::to_string(maxBytes));
    std::string out(std::size_t(st.st_size), '\0');
    std::size_t got = 0;
    while (got < out.size()) {
        const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) throw IoError(printable(path) + ": cannot read " + what + " file (" + std::strerror(errno) + ")");
        if (n == 0) break; // shrank while being read
        got += std::size_t(n);
    }
    out.resize(got);
    return out;
}

void InputSet::add(const std::vector<std::string>& paths)
{
    for (const auto& p : paths) add(p);
}

void InputSet::add(const std::string& path)
{
    if (path.empty()) return;
    addOne(path);
    std::error_code ec;
    if (fs::is_directory(path, ec))
        for (const auto& e : fs::directory_iterator(path, ec)) addOne(e.path().string());
}

void InputSet::addOne(const std::string& path)
{
    std::error_code ec;
    struct stat st {};
    std::pair<std::uint64_t, std::uint64_t> id{~0ull, ~0ull};
    if (::stat(path.c_str(), &st) == 0) {
        id = {std::uint64_t(st.st_dev), std::uint64_t(st.st_ino)};
        mIds.insert(id);
    }
    mNames.insert(fs::weakly_canonical(fs::absolute(path, ec), ec).lexically_normal().string());
    mShown.push_back(path);
    mShownIds.push_back(id);
}

void InputSet::check(const std::string& output) const
{
    if (output.empty()) return;
    std::error_code ec;
    struct stat st {};
    const bool exists = ::stat(output.c_str(), &st) == 0;
    const std::pair<std::uint64_t, std::uint64_t> id{std::uint64_t(st.st_dev), std::uint64_t(st.st_ino)};
    const std::string name = fs::weakly_canonical(fs::absolute(output, ec), ec).lexically_normal().string();
    const bool hit = (exists && mIds.count(id)) || mNames.count(name);
    if (!hit) return;
    std::string which;
    for (std::size_t i = 0; i < mShown.size() && which.empty(); ++i) {
        const std::string n = fs::weakly_canonical(fs::absolute(mShown[i], ec), ec).lexically_normal().string();
        if ((exists && mShownIds[i] == id) || n == name) which = mShown[i];
    }
    throw ValueError(printable(output) + ": output would overwrite the input " + printable(which));
}

} // namespace cubist
