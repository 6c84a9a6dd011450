"""toonrig's desktop application (PySide6)."""
