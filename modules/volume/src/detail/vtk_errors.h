#pragma once
// VTK's error reports caught as text (never printed), for the readers and the .vti writer.
#include <algorithm>
#include <string>
#include <vtkCommand.h>

namespace cubist::volume::detail {

/// Collects the first error a VTK algorithm reports instead of letting it print.
class ErrorCatcher : public vtkCommand {
public:
    static ErrorCatcher* New() { return new ErrorCatcher; }
    void Execute(vtkObject*, unsigned long, void* data) override
    {
        if (message.empty() && data) message = static_cast<const char*>(data);
    }
    std::string message;
};

inline std::string firstLine(std::string s)
{
    s.erase(std::remove(s.begin(), s.end(), '\r'), s.end());
    std::replace(s.begin(), s.end(), '\n', ' ');
    return s.size() > 200 ? s.substr(0, 200) + "..." : s;
}


} // namespace cubist::volume::detail
