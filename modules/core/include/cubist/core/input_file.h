#pragma once
// Reading inputs as an attacker cannot abuse them: only regular files (never a FIFO, a device
// or a folder), with a size cap checked before memory is taken; and the set of every file a
// command reads, against which each output path is checked so that no input is overwritten.
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace cubist {

/// Throws IoError "PATH: not a regular file (a FIFO; expected a WHAT file)" unless `path` is
/// an existing regular file (links are followed). Never blocks on a FIFO.
void requireRegularFile(const std::string& path, const std::string& what);

/// The whole of a small text or binary input (style, lines, keys files; `.cbs` solids), read
/// with the checks of requireRegularFile and refused when larger than `maxBytes`, before any
/// allocation. Throws IoError naming the path, the size and the cap.
std::string readInputFile(const std::string& path, std::size_t maxBytes, const std::string& what);

/// Size caps of small inputs (documented in the README).
constexpr std::size_t kMaxTextInputBytes = std::size_t(16) << 20; ///< style, lines, keys JSON

/// Every file a command reads. check() throws ValueError when an output path names one of
/// them, by identity (device and inode, so links and other spellings are caught) for files
/// that exist and by normalised path otherwise. add() takes any number of paths cheaply: a
/// 3000-frame input sequence is 3000 entries, and a check costs one stat.
class InputSet {
public:
    InputSet() = default;
    /// Adds one path (empty paths are ignored). A folder adds itself and the files in it.
    void add(const std::string& path);
    void add(const std::vector<std::string>& paths);
    void check(const std::string& output) const;
    bool empty() const { return mIds.empty() && mNames.empty(); }

private:
    std::set<std::pair<std::uint64_t, std::uint64_t>> mIds; ///< (st_dev, st_ino)
    std::set<std::string> mNames;                             ///< weakly canonical paths
    std::vector<std::string> mShown;                          ///< as given, for messages
    std::vector<std::pair<std::uint64_t, std::uint64_t>> mShownIds;
    void addOne(const std::string& path);
};

} // namespace cubist
