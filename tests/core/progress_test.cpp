#include <cubist/core/error.h>
#include <cubist/core/progress.h>

#include <gtest/gtest.h>

using namespace cubist;

TEST(Progress, CallbackCanCancel)
{
    EXPECT_NO_THROW(reportProgress({}, 1, 2));
    int calls = 0;
    ProgressFn fn = [&](std::int64_t done, std::int64_t total) {
        ++calls;
        EXPECT_LE(done, total);
        return done < 2;
    };
    EXPECT_NO_THROW(reportProgress(fn, 1, 3));
    EXPECT_THROW(reportProgress(fn, 2, 3), Cancelled);
    EXPECT_EQ(calls, 2);
}

TEST(Progress, BarObeysEnvironment)
{
    setenv("CUBIST_PROGRESS", "1", 1);
    EXPECT_TRUE(ProgressBar::enabledByDefault());
    setenv("CUBIST_PROGRESS", "0", 1);
    EXPECT_FALSE(ProgressBar::enabledByDefault());
}

TEST(Progress, BarIsSilentForShortWorkAndDrawsForLong)
{
    setenv("CUBIST_PROGRESS", "1", 1);
    testing::internal::CaptureStderr();
    {
        ProgressBar quick("quick");
        quick.update(5, 10);
        quick.finish();
    }
    EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
    testing::internal::CaptureStderr();
    {
        ProgressBar slow("slow");
        slow.update(1, 4);
        const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(1100);
        while (std::chrono::steady_clock::now() < until) {
        }
        slow.update(3, 4);
        slow.finish();
    }
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(err.find("slow ["), std::string::npos) << err;
    EXPECT_NE(err.find("3/4"), std::string::npos) << err;
    EXPECT_EQ(err.back(), '\n');
    setenv("CUBIST_PROGRESS", "0", 1);
}
