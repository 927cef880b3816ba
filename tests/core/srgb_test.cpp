#include <cubist/core/srgb.h>

#include <gtest/gtest.h>

using namespace cubist;

// Lossless sources must survive decode-to-linear and encode-back exactly.
TEST(Srgb, EveryCodeRoundTripsExactly)
{
    for (int bits : {8, 16}) {
        const auto& t = srgbDecodeTable(bits);
        ASSERT_EQ(t.size(), std::size_t(1) << bits);
        for (std::size_t c = 0; c < t.size(); ++c)
            ASSERT_EQ(encodeSrgb(t[c], bits), c) << bits << "-bit code " << c;
    }
}

TEST(Srgb, TransferIsMonotoneAndHitsEnds)
{
    const auto& t = srgbDecodeTable(8);
    EXPECT_EQ(t.front(), 0.0f);
    EXPECT_EQ(t.back(), 1.0f);
    for (std::size_t c = 1; c < t.size(); ++c) EXPECT_GT(t[c], t[c - 1]);
    EXPECT_NEAR(srgbToLinear(0.5), 0.214041, 1e-6); // the standard's mid grey
    EXPECT_EQ(encodeSrgb(-1.0f, 8), 0);
    EXPECT_EQ(encodeSrgb(7.0f, 8), 255); // out-of-range light clamps
}
