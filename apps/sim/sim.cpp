// SPDX-License-Identifier: BSD-3-Clause
// Placeholder translation unit; the sim area fills this library.
namespace undergrowth::apps {}
