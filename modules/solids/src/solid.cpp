#include <cubist/core/error.h>
#include <cubist/solids/solid.h>

namespace cubist::solids {

const char* toString(SolidKind k)
{
    switch (k) {
    case SolidKind::Worm: return "worm";
    case SolidKind::Shard: return "shard";
    case SolidKind::KdCell: return "kd-cell";
    }
    return "?";
}

bool Solid::hasTrack(const std::string& name) const
{
    for (const auto& [n, t] : tracks)
        if (n == name) return true;
    return false;
}

const Track& Solid::track(const std::string& name) const
{
    for (const auto& [n, t] : tracks)
        if (n == name) return t;
    throw ValueError(std::string(toString(kind)) + " solid " + std::to_string(id) + ": no track '" + name + "'");
}

std::vector<double> Solid::evaluate(double t) const
{
    std::vector<double> out;
    out.reserve(tracks.size());
    for (const auto& [n, tr] : tracks) out.push_back(tr.at(t));
    return out;
}

} // namespace cubist::solids
