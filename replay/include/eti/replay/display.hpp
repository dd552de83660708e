#pragma once
// Whether a window can open. HighGUI's Qt aborts the process when it finds no display; a window is opened only
// after this check, so the user gets one line naming what to do instead.
#include <optional>
#include <string>
#include <string_view>

namespace eti::render {
/// Why no window can open (DISPLAY unset, or no X server answering on its socket); empty when one can, or when
/// QT_QPA_PLATFORM names another platform (Qt's own choice then). A DISPLAY on another host is taken as reachable.
std::optional<std::string> missing_display();
/// Throws eti::Error "`command` needs a display (why); `alternatives`" when missing_display() says so.
void require_display(std::string_view command, std::string_view alternatives);
}  // namespace eti::render
