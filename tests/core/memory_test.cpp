#include <cubist/core/memory.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>
#include <unistd.h>
#include <vector>

namespace {

std::uint64_t residentBytes()
{
    std::ifstream f("/proc/self/statm");
    std::uint64_t size = 0, resident = 0;
    f >> size >> resident;
    return resident * std::uint64_t(::sysconf(_SC_PAGESIZE));
}

} // namespace

// Pages freed below a block still in use stay resident (free gives back only a heap's top);
// releaseFreeMemory gives them back. In a thread of its own, so that they lie in a thread's
// arena as a streamed pass's windows leave them.
TEST(Memory, ReleaseFreeMemoryGivesBackPagesFreedBelowABlockInUse)
{
#if defined(__SANITIZE_ADDRESS__) || !defined(__GLIBC__)
    GTEST_SKIP() << "glibc's malloc only (AddressSanitizer has its own)";
#else
    std::uint64_t held = 0, released = 0;
    std::thread([&] {
        constexpr std::size_t kBlock = 16 << 10, kBlocks = 4096; // 64 MiB, below the mmap threshold
        std::vector<void*> blocks(kBlocks);
        for (auto& b : blocks) {
            b = std::malloc(kBlock);
            ASSERT_NE(b, nullptr);
            std::memset(b, 1, kBlock);
        }
        void* pin = std::malloc(kBlock); // above them all: the heap's top cannot shrink past it
        ASSERT_NE(pin, nullptr);
        std::memset(pin, 1, kBlock);
        const std::uint64_t before = residentBytes();
        for (auto& b : blocks) std::free(b);
        held = before - std::min(before, residentBytes());
        const std::uint64_t freed = residentBytes();
        cubist::releaseFreeMemory();
        released = freed - std::min(freed, residentBytes());
        std::free(pin);
    }).join();
    EXPECT_LT(held, std::uint64_t(16) << 20) << "free() alone gave back most of them: the test shows nothing";
    EXPECT_GT(released, std::uint64_t(48) << 20) << "released " << released << " bytes of 64 MiB freed";
#endif
}
