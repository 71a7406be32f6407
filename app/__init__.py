"""rpr-lab: the viser app that shows the RPR arm and its dynamics live in the browser."""
