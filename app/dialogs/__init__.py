"""The app's dialogs and the actions that open them: sources, calibrations, project settings."""
