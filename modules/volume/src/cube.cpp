#include <cubist/core/error.h>
#include <cubist/volume/vdb.h>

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
    throw ValueError(c.info.source + ": no field '" + name + "' (fields: " + fieldList(c) + ")");
}

FieldType Cube::fieldType(const std::string& name) const
{
    auto g = findGrid(*this, name);
    if (g->isType<openvdb::FloatGrid>()) return FieldType::Float;
    if (g->isType<openvdb::Vec3fGrid>()) return FieldType::Vec3;
    throw ValueError(info.source + ": field '" + name + "' has type " + g->valueType() +
                     ", expected float or vec3s");
}

openvdb::FloatGrid::Ptr floatGrid(const Cube& c, const std::string& name)
{
    auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(findGrid(c, name));
    if (!g) throw ValueError(c.info.source + ": field '" + name + "' is not a float grid");
    return g;
}

openvdb::Vec3fGrid::Ptr vec3Grid(const Cube& c, const std::string& name)
{
    auto g = openvdb::gridPtrCast<openvdb::Vec3fGrid>(findGrid(c, name));
    if (!g) throw ValueError(c.info.source + ": field '" + name + "' is not a vec3 grid");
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
    throw ValueError(info.source + ": several fields (" + fieldList(*this) +
                     "); choose one with --field");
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
    m.insertMeta("source", openvdb::StringMetadata(i.source));
    m.insertMeta("color_space", openvdb::StringMetadata(i.colorSpace));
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
    const int version = geti("cubist_version", 0);
    if (version > 1)
        throw IoError(path + ": written by a newer cubist (format version " +
                      std::to_string(version) + ", this build reads 1)");
    i.kind = gets("kind", "volume");
    i.width = geti("width", 0);
    i.height = geti("height", 0);
    i.depth = geti("frame_count", 0);
    i.firstFrame = geti("first_frame", 0);
    i.sourceFrames = geti("source_frame_count", i.depth);
    i.fps = getd("fps", 0);
    i.scale = getd("scale", 1);
    i.source = gets("source", path);
    i.colorSpace = gets("color_space", "");
    return i;
}

} // namespace cubist::volume
