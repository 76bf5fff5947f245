// SPDX-License-Identifier: BSD-3-Clause
// Placeholder translation unit; the I/O area fills undergrowth::io.
namespace undergrowth::io {}
