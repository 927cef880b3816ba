// Chunked .vdb cubes (issue 15, item 4): an index beside a folder of chunk files, read back
// equal to the one-file cube, reading only the chunks a window meets, and refusing an index or
// chunk that lies.
#include <cubist/core/error.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "detail/grid_builder.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

namespace fs = std::filesystem;
using namespace cubist;

namespace {

/// A 37x23xD video cube: a Vec3 colour with zero (inactive) voxels in a moving stripe and a
/// float alpha, every value distinct enough that a misplaced frame shows.
volume::Cube testCube(int D)
{
    const int W = 37, H = 23;
    volume::Cube cube;
    cube.info = test::videoInfo(W, H, D, "generated");
    volume::detail::SlabBuilder c(W, H, 3, volume::kColorField, "generated"), a(W, H, 1, volume::kAlphaField, "generated");
    std::vector<float> rgb(std::size_t(W) * H * 3), al(std::size_t(W) * H);
    for (int z = 0; z < D; ++z) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const bool gap = (x + z) % 11 == 0;
                const std::size_t i = std::size_t(y) * W + x;
                for (int k = 0; k < 3; ++k) rgb[i * 3 + k] = gap ? 0.0f : float(0.001 * (x + 1) + 0.01 * y + 0.1 * k + 1e-4 * z);
                al[i] = float((x * 7 + y * 3 + z) % 17) / 16.0f;
            }
        c.addSlice(rgb.data());
        a.addSlice(al.data());
    }
    for (auto g : {c.finish(), a.finish()}) {
        g->setTransform(volume::cubeTransform(cube.info));
        volume::setGrid(cube, g);
    }
    return cube;
}

/// Every voxel of every field of `a` and `b` (values and active states) and their info agree.
void expectSameCube(const volume::Cube& a, const volume::Cube& b)
{
    ASSERT_EQ(a.info.width, b.info.width);
    ASSERT_EQ(a.info.height, b.info.height);
    ASSERT_EQ(a.info.depth, b.info.depth);
    EXPECT_EQ(a.info.firstFrame, b.info.firstFrame);
    EXPECT_EQ(a.info.fps, b.info.fps);
    EXPECT_EQ(a.info.kind, b.info.kind);
    auto sorted = [](std::vector<std::string> v) {
        std::sort(v.begin(), v.end());
        return v;
    };
    ASSERT_EQ(sorted(a.fieldNames()), sorted(b.fieldNames()));
    for (const auto& name : a.fieldNames()) {
        if (a.fieldType(name) == volume::FieldType::Vec3) {
            const auto ga = volume::vec3Grid(a, name), gb = volume::vec3Grid(b, name);
            EXPECT_EQ(ga->activeVoxelCount(), gb->activeVoxelCount()) << name;
            auto acc = gb->getConstAccessor();
            for (auto it = ga->cbeginValueOn(); it; ++it) {
                ASSERT_TRUE(acc.isValueOn(it.getCoord())) << name << " " << it.getCoord();
                ASSERT_EQ(*it, acc.getValue(it.getCoord())) << name << " " << it.getCoord();
            }
        } else {
            const auto ga = volume::floatGrid(a, name), gb = volume::floatGrid(b, name);
            EXPECT_EQ(ga->activeVoxelCount(), gb->activeVoxelCount()) << name;
            auto acc = gb->getConstAccessor();
            for (auto it = ga->cbeginValueOn(); it; ++it) {
                ASSERT_TRUE(acc.isValueOn(it.getCoord())) << name << " " << it.getCoord();
                ASSERT_EQ(*it, acc.getValue(it.getCoord())) << name << " " << it.getCoord();
            }
        }
    }
}

std::string chunkDirOf(const std::string& index)
{
    std::string found;
    for (const auto& e : fs::directory_iterator(fs::path(index).parent_path()))
        if (e.is_directory() && e.path().filename().string().rfind(fs::path(index).filename().string() + ".chunks-", 0) == 0) {
            EXPECT_TRUE(found.empty()) << "two chunk folders beside " << index;
            found = e.path().string();
        }
    return found;
}

/// Rewrites the index at `path` with one file metadata entry changed.
void editIndex(const std::string& path, const std::function<void(openvdb::MetaMap&)>& edit)
{
    openvdb::io::File in(path);
    in.open(false);
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    edit(*meta);
    openvdb::io::File out(path);
    out.write(*grids, *meta);
    out.close();
}

} // namespace

TEST(ChunkedVdb, ReadsBackTheWholeCubeAndAnyFramesAsTheOneFileDoes)
{
    test::TempDir dir;
    volume::initOpenVdb();
    const volume::Cube cube = testCube(70); // 5 chunks of 16, the last of 6 frames
    volume::saveVdb(cube, dir / "one.vdb");
    volume::saveChunkedVdb(cube, dir / "long.vdb", 16);
    EXPECT_EQ(volume::vdbChunkFrames(dir / "long.vdb"), 16);
    EXPECT_EQ(volume::vdbChunkFrames(dir / "one.vdb"), 0);
    const std::string chunks = chunkDirOf(dir / "long.vdb");
    ASSERT_FALSE(chunks.empty());
    EXPECT_EQ(test::listFiles(chunks).size(), 5u);

    expectSameCube(volume::loadCube(dir / "one.vdb"), volume::loadCube(dir / "long.vdb"));
    for (const auto& [a, b] : std::vector<std::pair<int, int>>{{0, 0}, {15, 16}, {20, 45}, {64, 69}, {3, 69}}) {
        volume::LoadOptions o;
        o.frames.first = a;
        o.frames.last = b;
        SCOPED_TRACE(std::to_string(a) + ":" + std::to_string(b));
        expectSameCube(volume::loadCube(dir / "one.vdb", o), volume::loadCube(dir / "long.vdb", o));
    }
    volume::LoadOptions w;
    w.window = volume::VoxelBox{{5, 3, 30}, {20, 17, 50}};
    w.fields = {volume::kAlphaField};
    expectSameCube(volume::loadCube(dir / "one.vdb", w), volume::loadCube(dir / "long.vdb", w));

    // the header alone: the index's info and each field's voxel count and range
    const volume::Cube head = volume::readVdbHeader(dir / "long.vdb");
    EXPECT_EQ(head.info.depth, 70);
    const auto hf = head.fields(), cf = cube.fields();
    ASSERT_EQ(hf.size(), cf.size());
    for (const auto& h : hf) {
        const auto c = std::find_if(cf.begin(), cf.end(), [&](const volume::FieldInfo& f) { return f.name == h.name; });
        ASSERT_NE(c, cf.end()) << h.name;
        EXPECT_EQ(h.activeVoxels, c->activeVoxels) << h.name;
        EXPECT_DOUBLE_EQ(h.min, c->min) << h.name;
        EXPECT_DOUBLE_EQ(h.max, c->max) << h.name;
    }
}

TEST(ChunkedVdb, OneFrameWindowsHoldThatFrameAloneInBothLayouts)
{
    // OpenVDB 10 reads a clip box flat along an axis as no clip at all (the whole grid) from
    // t = 16 on: a one-frame window must still hold that frame alone, in either layout
    test::TempDir dir;
    volume::initOpenVdb();
    const volume::Cube cube = testCube(70);
    volume::saveVdb(cube, dir / "one.vdb");
    volume::saveChunkedVdb(cube, dir / "long.vdb", 16);
    const auto whole = volume::floatGrid(cube, volume::kAlphaField);
    for (const std::string file : {"one.vdb", "long.vdb"})
        for (int t : {0, 15, 16, 17, 31, 32, 47, 64, 69}) {
            SCOPED_TRACE(file + " frame " + std::to_string(t));
            volume::LoadOptions o;
            o.frames.first = o.frames.last = t;
            const volume::Cube one = volume::loadCube(dir / file, o);
            EXPECT_EQ(one.info.depth, 1);
            EXPECT_EQ(one.info.firstFrame, t);
            const auto g = volume::floatGrid(one, volume::kAlphaField);
            const auto b = g->evalActiveVoxelBoundingBox();
            EXPECT_EQ(b.min().z(), 0);
            EXPECT_EQ(b.max().z(), 0);
            std::uint64_t expected = 0;
            auto acc = whole->getConstAccessor();
            for (int y = 0; y < 23; ++y)
                for (int x = 0; x < 37; ++x)
                    if (acc.isValueOn({x, y, t})) {
                        ++expected;
                        EXPECT_EQ(g->tree().getValue({x, y, 0}), acc.getValue({x, y, t}));
                    }
            EXPECT_EQ(g->activeVoxelCount(), expected);
            // the window option, unshifted: only frame t
            volume::LoadOptions w;
            w.window = volume::VoxelBox{{0, 0, t}, {36, 22, t}};
            const auto gw = volume::floatGrid(volume::loadCube(dir / file, w), volume::kAlphaField);
            EXPECT_EQ(gw->activeVoxelCount(), expected);
        }
}

TEST(ChunkedVdb, AWindowOpensOnlyTheChunksItMeets)
{
    test::TempDir dir;
    volume::initOpenVdb();
    const volume::Cube cube = testCube(64);
    volume::saveChunkedVdb(cube, dir / "long.vdb", 16);
    const std::string chunks = chunkDirOf(dir / "long.vdb");
    // frames 16..31 live in chunk_000016 alone: remove every other chunk
    for (const auto& f : test::listFiles(chunks))
        if (fs::path(f).filename() != "chunk_000016.vdb") fs::remove(f);
    volume::LoadOptions o;
    o.frames.first = 18;
    o.frames.last = 29;
    const volume::Cube part = volume::loadCube(dir / "long.vdb", o);
    EXPECT_EQ(part.info.depth, 12);
    EXPECT_EQ(part.info.firstFrame, 18);
    EXPECT_GT(volume::vec3Grid(part, volume::kColorField)->activeVoxelCount(), 0u);
    // the whole cube needs chunk_000000: one line naming it
    const std::string e = test::errorOf([&] { volume::loadCube(dir / "long.vdb"); });
    EXPECT_NE(e.find("chunk_000000.vdb is missing"), std::string::npos) << e;
    EXPECT_NE(e.find("long.vdb"), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

TEST(ChunkedVdb, RefusesAnIndexOrAChunkThatLies)
{
    test::TempDir dir;
    volume::initOpenVdb();
    const volume::Cube cube = testCube(48);
    const std::string index = dir / "long.vdb";
    auto fresh = [&] {
        for (const auto& e : fs::directory_iterator(dir.path())) fs::remove_all(e.path());
        volume::saveChunkedVdb(cube, index, 16);
    };
    auto expectError = [&](const std::vector<std::string>& mentions) {
        const std::string e = test::errorOf([&] { volume::loadCube(index); });
        for (const auto& m : mentions) EXPECT_NE(e.find(m), std::string::npos) << "'" << m << "' not in: " << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    };
    fresh();
    editIndex(index, [](openvdb::MetaMap& m) { m.insertMeta("cubist_chunk_count", openvdb::Int32Metadata(2)); });
    expectError({"long.vdb", "names 2 chunks of 16 frames for 48 frames (expected 3)"});
    fresh();
    editIndex(index, [](openvdb::MetaMap& m) { m.insertMeta("cubist_chunk_frames", openvdb::Int32Metadata(12)); });
    expectError({"long.vdb", "chunk frames 12", "multiple of 8"});
    fresh();
    editIndex(index, [](openvdb::MetaMap& m) { m.insertMeta("cubist_chunk_dir", openvdb::StringMetadata("../../etc")); });
    expectError({"long.vdb", "chunk folder '../../etc'"});
    fresh();
    editIndex(index, [](openvdb::MetaMap& m) { m.insertMeta("cubist_chunk_frames", openvdb::Int32Metadata(1 << 30)); });
    expectError({"long.vdb", "chunk frames 1073741824"});
    // a chunk file swapped for another of the same cube
    fresh();
    {
        const std::string chunks = chunkDirOf(index);
        fs::copy_file(chunks + "/chunk_000032.vdb", chunks + "/chunk_000016.vdb", fs::copy_options::overwrite_existing);
    }
    expectError({"chunk_000016.vdb", "the chunk from frame 32", "expected the chunk from frame 16"});
    // the chunk of another cube (another source frame range) at the same place
    fresh();
    {
        volume::Cube other = testCube(48);
        other.info.firstFrame = 5;
        volume::saveChunkedVdb(other, dir / "other.vdb", 16);
        fs::copy_file(chunkDirOf(dir / "other.vdb") + "/chunk_000016.vdb", chunkDirOf(index) + "/chunk_000016.vdb",
                      fs::copy_options::overwrite_existing);
    }
    expectError({"chunk_000016.vdb", "a chunk of another cube"});
    // a truncated chunk is refused naming it
    fresh();
    {
        const std::string chunks = chunkDirOf(index);
        const std::string bytes = test::slurp(chunks + "/chunk_000016.vdb");
        test::spit(chunks + "/chunk_000016.vdb", bytes.substr(0, bytes.size() / 2));
    }
    expectError({"chunk_000016.vdb"});
}

TEST(ChunkedVdb, WritesNothingUnlessFinishedAndReplacesAnOldIndexsChunks)
{
    test::TempDir dir;
    volume::initOpenVdb();
    const volume::Cube cube = testCube(40);
    {
        volume::ChunkedVdbWriter w(dir / "x.vdb", 16);
        volume::Cube part;
        part.info = cube.info;
        for (const auto& g : cube.grids()->grids) {
            auto copy = g->deepCopyGrid();
            volume::setGrid(part, copy);
        }
        // a chunk holding all 40 frames is not the chunk of frames 0..15
        const std::string e = test::errorOf([&] { w.add(part); });
        EXPECT_NE(e.find("holds frames 0 to 39 (expected only frames 0 to 15)"), std::string::npos) << e;
    }
    EXPECT_TRUE(test::listFiles(dir.path()).empty());
    {
        volume::ChunkedVdbWriter w(dir / "x.vdb", 8);
        volume::Cube empty;
        empty.info = cube.info;
        EXPECT_NE(test::errorOf([&] { w.add(empty); }).find("has no fields"), std::string::npos);
        // destroyed unfinished: nothing stays
    }
    EXPECT_TRUE(test::listFiles(dir.path()).empty());
    EXPECT_NE(test::errorOf([&] { volume::ChunkedVdbWriter(dir / "x.vdb", 12); }).find("chunk frames 12"), std::string::npos);
    EXPECT_NE(test::errorOf([&] { volume::ChunkedVdbWriter(dir / "x.vdb", 0); }).find("multiple of 8"), std::string::npos);

    volume::saveChunkedVdb(cube, dir / "x.vdb", 16);
    const std::string first = chunkDirOf(dir / "x.vdb");
    volume::saveChunkedVdb(cube, dir / "x.vdb", 8);
    const std::string second = chunkDirOf(dir / "x.vdb"); // fails when two folders are left
    EXPECT_NE(first, second);
    EXPECT_FALSE(fs::exists(first));
    EXPECT_EQ(test::listFiles(second).size(), 5u);
    expectSameCube(cube, volume::loadCube(dir / "x.vdb"));
    // the input is never the output
    volume::Cube fromFile = volume::loadCube(dir / "x.vdb");
    EXPECT_NE(test::errorOf([&] { volume::saveChunkedVdb(fromFile, dir / "x.vdb", 8); }).find("x.vdb"), std::string::npos);
    EXPECT_TRUE(fs::exists(dir / "x.vdb"));
    expectSameCube(cube, volume::loadCube(dir / "x.vdb"));
}

namespace {

/// testCube(40) with a tile: alpha's leaf at (0, 0, 8) filled by one active value, which the
/// tree keeps as a tile (cubeFrames and takeFrames cut tiles, and move only leaves).
volume::Cube tiledCube()
{
    volume::Cube cube = testCube(40);
    volume::floatGrid(cube, volume::kAlphaField)->tree().fill(openvdb::CoordBBox({0, 0, 8}, {7, 7, 15}), 0.25f, true);
    return cube;
}

/// The grids' leaves (origin, value mask, every voxel's value), active tiles (box, value),
/// transform and metadata agree: the same grids, whichever nodes hold them.
template <typename GridT>
void expectSameGrid(const GridT& a, const GridT& b)
{
    const std::string name = a.getName();
    EXPECT_EQ(name, b.getName());
    EXPECT_EQ(a.tree().leafCount(), b.tree().leafCount()) << name;
    for (auto leaf = a.tree().cbeginLeaf(); leaf; ++leaf) {
        const auto* other = b.tree().probeConstLeaf(leaf->origin());
        ASSERT_NE(other, nullptr) << name << " " << leaf->origin();
        EXPECT_TRUE(leaf->getValueMask() == other->getValueMask()) << name << " " << leaf->origin();
        for (openvdb::Index i = 0; i < GridT::TreeType::LeafNodeType::SIZE; ++i)
            ASSERT_EQ(leaf->getValue(i), other->getValue(i)) << name << " " << leaf->origin() << " voxel " << i;
    }
    using Tile = std::pair<openvdb::CoordBBox, typename GridT::ValueType>;
    auto tiles = [](const GridT& g) {
        std::vector<Tile> out;
        auto it = g.tree().cbeginValueOn();
        it.setMaxDepth(GridT::TreeType::ValueOnCIter::LEAF_DEPTH - 1);
        for (; it; ++it) out.emplace_back(it.getBoundingBox(), *it);
        return out;
    };
    EXPECT_EQ(tiles(a), tiles(b)) << name;
    EXPECT_TRUE(a.transform() == b.transform()) << name;
    EXPECT_EQ(a.metaCount(), b.metaCount()) << name;
    for (auto it = a.beginMeta(); it != a.endMeta(); ++it) {
        const auto m = b[it->first];
        ASSERT_TRUE(bool(m)) << name << " " << it->first;
        EXPECT_EQ(it->second->str(), m->str()) << name << " " << it->first;
    }
}

void expectSameGrids(const volume::Cube& a, const volume::Cube& b)
{
    ASSERT_EQ(a.fieldNames(), b.fieldNames());
    expectSameGrid(*volume::vec3Grid(a, volume::kColorField), *volume::vec3Grid(b, volume::kColorField));
    expectSameGrid(*volume::floatGrid(a, volume::kAlphaField), *volume::floatGrid(b, volume::kAlphaField));
}

} // namespace

TEST(ChunkedVdb, TakeFramesGivesCubeFramesGridsMovingTheLeavesOutOfTheCube)
{
    volume::Cube cube = tiledCube();
    const volume::Cube fresh = tiledCube(); // what `cube` was
    const volume::Cube copied = volume::cubeFrames(fresh, 8, 23, 16);
    const auto* leaf = volume::vec3Grid(cube, volume::kColorField)->tree().probeConstLeaf({8, 8, 16});
    ASSERT_NE(leaf, nullptr);
    const volume::Cube taken = volume::takeFrames(cube, 8, 23, 16);
    expectSameGrids(taken, copied);
    EXPECT_EQ(taken.info.depth, copied.info.depth);
    // moved, not copied: the leaf of frames 16..23 itself, now at frames 32..39
    EXPECT_EQ(volume::vec3Grid(taken, volume::kColorField)->tree().probeConstLeaf({8, 8, 32}), leaf);
    // the cube kept its other leaves, its tile and its metadata, and reads 0 where leaves left
    for (const auto& name : fresh.fieldNames()) {
        const auto was = findGrid(fresh, name), now = findGrid(cube, name);
        EXPECT_EQ(now->activeVoxelCount(), was->activeVoxelCount() - findGrid(taken, name)->activeVoxelCount() +
                                               (name == volume::kAlphaField ? 8 * 8 * 8 : 0))
            << name; // alpha's tile at frames 8..15 is in both
        EXPECT_TRUE(now->transform() == was->transform()) << name;
        EXPECT_TRUE(now->getMetadata<openvdb::DoubleMetadata>("value_max")) << name;
    }
    { // (nowColor holds the grid: released before the cube's grids move again)
        const auto wasColor = volume::vec3Grid(fresh, volume::kColorField);
        const auto nowColor = volume::vec3Grid(cube, volume::kColorField);
        for (auto l = wasColor->tree().cbeginLeaf(); l; ++l) {
            const int z = l->origin().z();
            const auto* kept = nowColor->tree().probeConstLeaf(l->origin());
            if (z >= 8 && z <= 23) {
                EXPECT_EQ(kept, nullptr) << l->origin();
                EXPECT_FALSE(nowColor->tree().isValueOn(l->origin().offsetBy(1, 1, 1))) << l->origin();
                EXPECT_EQ(nowColor->tree().getValue(l->origin().offsetBy(1, 1, 1)), openvdb::Vec3f(0.0f)) << l->origin();
            } else {
                ASSERT_NE(kept, nullptr) << l->origin();
                EXPECT_TRUE(kept->getValueMask() == l->getValueMask()) << l->origin();
                EXPECT_EQ(kept->getValue(3), l->getValue(3)) << l->origin();
            }
        }
    }
    EXPECT_EQ(volume::floatGrid(cube, volume::kAlphaField)->tree().getValue({3, 3, 12}), 0.25f); // the tile stays
    // what is left moves on too: frames 0..7 and 24..39 give the rest of cubeFrames' frames
    expectSameGrids(volume::takeFrames(cube, 24, 39, -24), volume::cubeFrames(fresh, 24, 39, -24));
    expectSameGrids(volume::takeFrames(cube, 0, 7, 0), volume::cubeFrames(fresh, 0, 7, 0));
    EXPECT_EQ(volume::vec3Grid(cube, volume::kColorField)->tree().leafCount(), 0u);
}

TEST(ChunkedVdb, TakeFramesCopiesGridsTheCubeSharesAndMovesNothingBeforeItsChecks)
{
    const volume::Cube fresh = tiledCube();
    const volume::Cube copied = volume::cubeFrames(fresh, 8, 31, -8);
    {
        volume::Cube cube = tiledCube();
        const volume::Cube alias = cube; // shares the grid list
        expectSameGrids(volume::takeFrames(cube, 8, 31, -8), copied);
        expectSameGrids(cube, fresh);
    }
    {
        volume::Cube cube = tiledCube();
        const auto held = findGrid(cube, volume::kColorField); // the colour grid held elsewhere too
        const auto tree = volume::floatGrid(cube, volume::kAlphaField)->copy(); // alpha's tree shared
        expectSameGrids(volume::takeFrames(cube, 8, 31, -8), copied);
        expectSameGrids(cube, fresh);
    }
    volume::Cube cube = tiledCube();
    volume::setGrid(cube, [] {
        auto g = openvdb::Int32Grid::create(0);
        g->setName("labels");
        g->tree().setValue({1, 1, 9}, 3);
        return g;
    }());
    EXPECT_THROW(volume::takeFrames(cube, 8, 31, -8), ValueError);
    EXPECT_THROW(volume::takeFrames(cube, 4, 31, 0), ValueError);
    EXPECT_THROW(volume::takeFrames(cube, 8, 31, 4), ValueError);
    EXPECT_EQ(volume::vec3Grid(cube, volume::kColorField)->tree().leafCount(),
              volume::vec3Grid(fresh, volume::kColorField)->tree().leafCount());
}
