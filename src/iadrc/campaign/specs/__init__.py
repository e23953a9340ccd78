"""The packaged campaign files (TOML), loaded by name with :func:`iadrc.campaign.load_campaign`."""
