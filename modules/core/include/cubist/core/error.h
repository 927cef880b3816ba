#pragma once
// cubist's exception hierarchy. Libraries throw; only apps/ turn these into exit codes.
#include <stdexcept>
#include <string>

namespace cubist {

/// Base of every error cubist throws on purpose. what() is one line naming the file or
/// value at fault and what was expected.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A file could not be opened, read, decoded or written.
class IoError : public Error {
public:
    using Error::Error;
};

/// A value (argument, parameter, voxel) is outside what is allowed.
class ValueError : public Error {
public:
    using Error::Error;
};

/// Long work was cancelled through a progress callback.
class Cancelled : public Error {
public:
    using Error::Error;
};

} // namespace cubist
