# Deliveries by day: every flight between 08:00 and 22:00 local time, evenly over those 14 hours
# (docs/model.md §14; an assumption to replace with your operation's own profile). Each flight's
# wind is then drawn from the record's hours at its clock hour, and its crash runs meet the people
# of that hour. Run the time-of-day target with it:
#     snakemake --cores 2 time_of_day --configfile config/examples/daytime-deliveries.yaml
# (a scenario of its own name, so that its results do not replace the default's).
scenario:
  name: delft-daytime
  label: "real Delft, deliveries 08:00-22:00"

demand:
  # share of the day's flights per local clock hour 0-23
  hourly_profile: [0, 0, 0, 0, 0, 0, 0, 0,
                   0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714,
                   0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714, 0.0714285714285714,
                   0, 0]
