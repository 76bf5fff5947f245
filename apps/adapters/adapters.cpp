// SPDX-License-Identifier: BSD-3-Clause
// Placeholder translation unit; the adapters area fills this library.
namespace undergrowth::apps {}
