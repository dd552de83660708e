#pragma once
// Base64 (RFC 4648, standard alphabet, '=' padding): binary file content carried inside JSON text (a scene's
// embedded patient meshes).
#include <string>
#include <string_view>

namespace eti {
std::string base64_encode(std::string_view bytes);
/// Throws eti::Error for a length that is not a multiple of 4 or a character outside the alphabet.
std::string base64_decode(std::string_view text);
}  // namespace eti
