#pragma once
// What every fuzz target shares: bad input must end in a cubist::Error, nothing else.
#include <cubist/core/error.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

namespace cubist::fuzz {

/// Runs `f`; returns normally for success or a cubist::Error, aborts (a finding) for any other
/// exception, so that raw library text (nlohmann, std::length_error, bad_alloc) is caught too.
template <class F>
void expectOnlyCubistErrors(F&& f)
{
    try {
        f();
    } catch (const cubist::Error&) {
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fuzz: escaped exception: %s\n", e.what());
        std::abort();
    }
}

} // namespace cubist::fuzz
