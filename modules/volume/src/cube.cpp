#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <cmath>

#include <mutex>
#include <openvdb/tools/Statistics.h>

namespace cubist::volume {

const char* toString(FieldType t) { return t == FieldType::Float ? "float" : "vec3"; }

void initOpenVdb()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

Cube::Cube() : mGrids(std::make_shared<CubeGrids>()) { initOpenVdb(); }

std::vector<std::string> Cube::fieldNames() const
{
    std::vector<std::string> names;
    for (const auto& g : mGrids->grids) names.push_back(g->getName());
    return names;
}

bool Cube::hasField(const std::string& name) const
{
    for (const auto& g : mGrids->grids)
        if (g->getName() == name) return true;
    return false;
}

static std::string fieldList(const Cube& c)
{
    std::string s;
    for (const auto& n : c.fieldNames()) s += (s.empty() ? "" : ", ") + n;
    return s.empty() ? "none" : s;
}

openvdb::GridBase::Ptr findGrid(const Cube& c, const std::string& name)
{
    for (const auto& g : c.grids()->grids)
        if (g->getName() == name) return g;
    throw ValueError(printable(c.info.source) + ": no field '" + printable(name) + "' (fields: " +
                     printable(fieldList(c)) + ")");
}

FieldType Cube::fieldType(const std::string& name) const
{
    auto g = findGrid(*this, name);
    if (g->isType<openvdb::FloatGrid>()) return FieldType::Float;
    if (g->isType<openvdb::Vec3fGrid>()) return FieldType::Vec3;
    throw ValueError(printable(info.source) + ": field '" + printable(name) + "' has type " + printable(g->valueType()) +
                     ", expected float or vec3s");
}

openvdb::FloatGrid::Ptr floatGrid(const Cube& c, const std::string& name)
{
    auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(findGrid(c, name));
    if (!g) throw ValueError(printable(c.info.source) + ": field '" + printable(name) + "' is not a float grid");
    return g;
}

openvdb::Vec3fGrid::Ptr vec3Grid(const Cube& c, const std::string& name)
{
    auto g = openvdb::gridPtrCast<openvdb::Vec3fGrid>(findGrid(c, name));
    if (!g) throw ValueError(printable(c.info.source) + ": field '" + printable(name) + "' is not a vec3 grid");
    return g;
}

void setGrid(Cube& c, openvdb::GridBase::Ptr grid)
{
    auto& v = c.grids()->grids;
    for (auto& g : v)
        if (g->getName() == grid->getName()) {
            g = grid;
            return;
        }
    v.push_back(grid);
}

std::string Cube::defaultField() const
{
    if (hasField(kColorField)) return kColorField;
    const auto names = fieldNames();
    if (names.size() == 1) return names[0];
    throw ValueError(printable(info.source) + ": several fields (" + printable(fieldList(*this)) +
                     "); choose one with the options' field");
}

std::vector<FieldInfo> Cube::fields() const
{
    std::vector<FieldInfo> out;
    for (const auto& g : mGrids->grids) {
        FieldInfo f;
        f.name = g->getName();
        f.type = g->isType<openvdb::Vec3fGrid>() ? FieldType::Vec3 : FieldType::Float;
        // A header-only grid (readVdbHeader) has no tree; its file statistics stand in.
        const auto fileCount = g->getMetadata<openvdb::Int64Metadata>("file_voxel_count");
        const auto fileMem = g->getMetadata<openvdb::Int64Metadata>("file_mem_bytes");
        const bool headerOnly = g->baseTree().leafCount() == 0 && fileCount;
        f.activeVoxels = headerOnly ? fileCount->value() : std::int64_t(g->activeVoxelCount());
        f.memoryBytes = headerOnly && fileMem ? fileMem->value() : std::int64_t(g->memUsage());
        if (auto m = g->getMetadata<openvdb::DoubleMetadata>("value_min")) {
            f.min = m->value();
            f.max = g->metaValue<double>("value_max");
            f.rangeKnown = true;
        } else if (auto fg = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g)) {
            auto ex = openvdb::tools::minMax(fg->tree());
            f.min = std::min<double>(ex.min(), fg->background());
            f.max = std::max<double>(ex.max(), fg->background());
            f.rangeKnown = true;
        } else if (auto vg = openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g)) {
            double lo = 0, hi = 0;
            for (auto it = vg->cbeginValueOn(); it; ++it)
                for (int k = 0; k < 3; ++k) {
                    lo = std::min<double>(lo, (*it)[k]);
                    hi = std::max<double>(hi, (*it)[k]);
                }
            f.min = lo;
            f.max = hi;
            f.rangeKnown = true;
        }
        out.push_back(f);
    }
    return out;
}

openvdb::math::Transform::Ptr cubeTransform(const CubeInfo& info)
{
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(openvdb::Vec3d(info.spacing.x, info.spacing.y, info.spacing.z));
    m.postTranslate(openvdb::Vec3d(info.origin.x, info.origin.y, info.origin.z));
    return openvdb::math::Transform::createLinearTransform(m);
}

void writeInfoMetadata(const CubeInfo& i, openvdb::MetaMap& m)
{
    m.insertMeta("cubist_version", openvdb::Int32Metadata(1));
    m.insertMeta("kind", openvdb::StringMetadata(i.kind));
    m.insertMeta("width", openvdb::Int32Metadata(i.width));
    m.insertMeta("height", openvdb::Int32Metadata(i.height));
    m.insertMeta("frame_count", openvdb::Int32Metadata(i.depth));
    m.insertMeta("first_frame", openvdb::Int32Metadata(i.firstFrame));
    m.insertMeta("source_frame_count", openvdb::Int32Metadata(i.sourceFrames));
    m.insertMeta("fps", openvdb::DoubleMetadata(i.fps));
    m.insertMeta("scale", openvdb::DoubleMetadata(i.scale));
    m.insertMeta("source", openvdb::StringMetadata(i.madeFrom.empty() ? i.source : i.madeFrom));
    m.insertMeta("color_space", openvdb::StringMetadata(i.colorSpace));
    if (i.turned())
        m.insertMeta("world_axes", openvdb::StringMetadata(std::to_string(i.axes[0]) + "," + std::to_string(i.axes[1]) + "," +
                                                           std::to_string(i.axes[2])));
}

CubeInfo readInfoMetadata(const openvdb::MetaMap& m, const std::string& path)
{
    CubeInfo i;
    auto geti = [&](const char* k, int def) {
        auto p = m.getMetadata<openvdb::Int32Metadata>(k);
        return p ? p->value() : def;
    };
    auto getd = [&](const char* k, double def) {
        auto p = m.getMetadata<openvdb::DoubleMetadata>(k);
        return p ? p->value() : def;
    };
    auto gets = [&](const char* k, const std::string& def) {
        auto p = m.getMetadata<openvdb::StringMetadata>(k);
        return p ? p->value() : def;
    };
    const std::string file = printable(path);
    const int version = geti("cubist_version", 0);
    if (version > 1)
        throw IoError(file + ": written by a newer cubist (format version " +
                      std::to_string(version) + ", this build reads 1)");
    if (version < 1)
        throw IoError(file + ": cubist format version " + std::to_string(version) + " (this build reads 1)");
    i.kind = gets("kind", "volume");
    if (i.kind != "video" && i.kind != "volume")
        throw ValueError(file + ": metadata kind '" + printable(i.kind.substr(0, 40)) + "' (expected video or volume)");
    // sizes are believed only within the caps (a width of 2^31-1 must not run away)
    auto side = [&](const char* k, int def) {
        const int v = geti(k, def);
        if (v < 1 || v > kMaxVolumeSide)
            throw ValueError(file + ": metadata " + k + " " + std::to_string(v) + " (expected 1 to " +
                             std::to_string(kMaxVolumeSide) + ")");
        return v;
    };
    i.width = side("width", 0);
    i.height = side("height", 0);
    i.depth = side("frame_count", 0);
    i.firstFrame = geti("first_frame", 0);
    i.sourceFrames = geti("source_frame_count", i.depth);
    if (i.firstFrame < 0 || i.sourceFrames < 0)
        throw ValueError(file + ": metadata first_frame " + std::to_string(i.firstFrame) + " or source_frame_count " +
                         std::to_string(i.sourceFrames) + " is negative");
    i.fps = getd("fps", 0);
    if (!std::isfinite(i.fps) || i.fps < 0 || i.fps > 1e6)
        throw ValueError(file + ": metadata fps " + std::to_string(i.fps) + " (expected 0 to 1000000)");
    i.scale = getd("scale", 1);
    if (!std::isfinite(i.scale) || !(i.scale > 0) || i.scale > 1e6)
        throw ValueError(file + ": metadata scale " + std::to_string(i.scale) + " (expected a positive number)");
    i.source = path;               // the file read: what errors name
    i.madeFrom = gets("source", ""); // what it was made from
    i.colorSpace = gets("color_space", "");
    const std::string axes = gets("world_axes", "0,1,2");
    const bool ok = axes.size() == 5 && axes[1] == ',' && axes[3] == ',' && axes[0] >= '0' && axes[0] <= '2' &&
                    axes[2] >= '0' && axes[2] <= '2' && axes[4] >= '0' && axes[4] <= '2' && axes[0] != axes[2] &&
                    axes[0] != axes[4] && axes[2] != axes[4];
    if (!ok)
        throw ValueError(file + ": metadata world_axes '" + printable(axes.substr(0, 40)) +
                         "' (expected a permutation of 0,1,2 such as 1,2,0)");
    i.axes = {axes[0] - '0', axes[2] - '0', axes[4] - '0'};
    return i;
}

} // namespace cubist::volume
